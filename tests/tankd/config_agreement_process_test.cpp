// What `tankd --check-config` accepts, tankd runs; what it rejects, tankd
// rejects with the same words; neither ever dies of a signal. Over the hostile
// but schema-valid configs of tests/tankd/hostile_configs.json (limits at and
// beyond their boundaries, and combinations): each is checked, then started on
// the sim driver with its sockets in a temporary directory, and stopped with
// SIGTERM once its loop has run two cycles (or its exit is collected).
#include <signal.h>

#include <gtest/gtest.h>

#include <cctype>
#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/sys/exit_codes.hpp"
#include "tankd_process.hpp"

namespace {

using namespace tank::process_test;

struct HostileConfig {
  std::string name;
  std::string expect;   // "accept" or "reject"
  std::string message;  // part of the problem a rejection names
  json patch;
};

std::vector<HostileConfig> load_hostile_configs() {
  std::ifstream in(TANK_SOURCE_DIR "/tests/tankd/hostile_configs.json");
  const json doc = json::parse(in);
  std::vector<HostileConfig> out;
  for (const json& c : doc.at("configs")) {
    out.push_back({c.at("name").get<std::string>(), c.at("expect").get<std::string>(),
                   c.value("message", std::string()), c.at("patch")});
  }
  return out;
}

// How a real start went: the exit code (after our SIGTERM when it ran), and
// whether its loop was seen running first.
struct StartOutcome {
  int rc{-1};
  bool ran{false};
  std::string err;
};

StartOutcome start_and_stop(const fs::path& config, const fs::path& dir) {
  const fs::path run_dir = dir / "run";
  fs::create_directories(run_dir);
  Process p = Process::spawn(
      {TANKD_BINARY, "--config", config.string(), "--runtime-dir", run_dir.string(), "--log-level", "warn"}, dir);
  StartOutcome o;
  // Not a timing bound: the wait ends as soon as the daemon either runs or exits.
  const auto until = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < until) {
    int status = 0;
    if (::waitpid(p.pid, &status, WNOHANG) == p.pid) {
      p.pid = -1;
      o.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      o.err = p.stderr_text();
      return o;
    }
    if (fs::exists(run_dir / "control.sock")) {
      try {
        const json st = request(run_dir / "control.sock", {{"cmd", "status"}});
        if (st.value("ok", false) && st["status"].value("cycles", 0U) >= 2U) {
          o.ran = true;
          break;
        }
      } catch (const tank::ipc::ClientError&) {
        // Not listening yet.
      }
    }
    std::this_thread::sleep_for(20ms);
  }
  p.kill(SIGTERM);
  o.rc = p.wait(30000ms);
  o.err = p.stderr_text();
  return o;
}

class CheckConfigAgreesWithStart : public ::testing::TestWithParam<HostileConfig> {};

TEST_P(CheckConfigAgreesWithStart, BothAcceptAndItRunsOrBothRejectAlike) {
  const HostileConfig& h = GetParam();
  TempDir dir;
  const fs::path config = write_config(dir.path(), h.patch);
  std::string check_err;
  std::string check_out;
  const int check_rc = run({TANKD_BINARY, "--check-config", "--config", config.string()}, dir.path(), &check_err,
                           &check_out);
  ASSERT_TRUE(check_rc == tank::sys::kExitOk || check_rc == tank::sys::kExitConfig)
      << "--check-config exit " << check_rc << "\n" << check_err;

  const StartOutcome start = start_and_stop(config, dir.path());
  ASSERT_LT(start.rc, 128) << "tankd died of signal " << start.rc - 128 << "\n" << start.err;
  ASSERT_GE(start.rc, 0) << "tankd did not stop on SIGTERM\n" << start.err;
  if (check_rc == tank::sys::kExitOk) {
    EXPECT_TRUE(start.ran) << "--check-config accepted it, but tankd exited " << start.rc << "\n" << start.err;
    EXPECT_EQ(start.rc, tank::sys::kExitOk) << start.err;
  } else {
    EXPECT_FALSE(start.ran);
    EXPECT_EQ(start.rc, tank::sys::kExitConfig) << start.err;
    EXPECT_EQ(start.err, check_err) << "the same problems, in the same words";
  }

  // The verdict the rules give this config (so the test also fails when a
  // check goes missing from both).
  if (h.expect == "accept") {
    EXPECT_EQ(check_rc, tank::sys::kExitOk) << check_err;
  } else {
    ASSERT_EQ(h.expect, "reject");
    EXPECT_EQ(check_rc, tank::sys::kExitConfig) << check_out;
    EXPECT_NE(check_err.find(h.message), std::string::npos) << "want '" << h.message << "' in:\n" << check_err;
  }
}

INSTANTIATE_TEST_SUITE_P(HostileConfigs, CheckConfigAgreesWithStart, ::testing::ValuesIn(load_hostile_configs()),
                         [](const ::testing::TestParamInfo<HostileConfig>& p) {
                           std::string n = p.param.name;
                           for (char& ch : n) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return n;
                         });

}  // namespace
