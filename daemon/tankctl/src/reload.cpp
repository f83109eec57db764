// tankctl reload: tankd re-reads its config file; prints what changed now and
// what needs a restart, or every problem of a rejected file.
#include <cstdio>

#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"

namespace tank::tankctl {

namespace {

int run_reload(const std::string& path) {
  const json resp = ipc::request(path, json{{"cmd", "reload"}});
  const std::string config = resp.value("config", std::string("the configuration"));
  if (!resp["ok"].get<bool>()) {
    if (resp.contains("problems") && resp["problems"].is_array()) {
      std::fprintf(stderr, "tankctl: reload rejected: %s is invalid; tankd keeps the running configuration:\n",
                   config.c_str());
      for (const auto& p : resp["problems"]) {
        std::fprintf(stderr, "  %s\n", p.is_string() ? p.get<std::string>().c_str() : p.dump().c_str());
      }
      return sys::kExitRefused;
    }
    const std::string error = resp.value("error", resp.dump());
    throw Failure(error.find("not authorized") != std::string::npos ? sys::kExitNoPerm : sys::kExitRefused,
                  "tankd: " + error);
  }
  const json applied = resp.value("applied", json::array());
  const json restart = resp.value("restart_required", json::array());
  auto change = [](const json& c) {
    return "  " + c.value("key", std::string("?")) + ": " + c.value("old", json()).dump() + " -> " +
           c.value("new", json()).dump();
  };
  if (applied.empty() && restart.empty()) {
    std::printf("reload: %s is valid; nothing changed\n", config.c_str());
    return sys::kExitOk;
  }
  std::printf("reload applied from %s\n", config.c_str());
  if (!applied.empty()) {
    std::printf("changed now:\n");
    for (const auto& c : applied) std::printf("%s\n", change(c).c_str());
  }
  if (!restart.empty()) {
    std::printf("needs restart (changed in the file; tankd runs the old value until 'systemctl restart tankd'):\n");
    for (const auto& c : restart) std::printf("%s\n", change(c).c_str());
  }
  return sys::kExitOk;
}

}  // namespace

void add_reload(CLI::App& app, Commands& out) {
  auto* reload = app.add_subcommand("reload", "Re-read tankd's config file; print what changed, or every problem");
  out.push_back({reload, [](const Sockets& s) { return run_reload(s.control); }});
}

}  // namespace tank::tankctl
