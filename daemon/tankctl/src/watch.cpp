// tankctl watch: one line per telemetry sample (or the raw NDJSON), until
// interrupted or tankd stops.
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>

#include "format.hpp"
#include "tank/control/safety.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"
#include "telemetry_stream.hpp"

namespace tank::tankctl {

namespace {

// Local wall-clock time of a telemetry line's `wall` (Unix seconds).
std::string wall_clock(const json& j) {
  const double wall = number_or_nan(j, "wall_s");
  if (!std::isfinite(wall)) return "--:--:--.---";
  const auto secs = static_cast<std::time_t>(std::floor(wall));
  const int ms = static_cast<int>((wall - std::floor(wall)) * 1000.0);
  std::tm tm{};
  ::localtime_r(&secs, &tm);
  char out[32];
  std::snprintf(out, sizeof out, "%02d:%02d:%02d.%03d", tm.tm_hour, tm.tm_min, tm.tm_sec, std::min(ms, 999));
  return out;
}

// ANSI colour of a safety state, from its row: green where the law's flow
// passes, red a fault (or a state this tankctl does not know), yellow the rest.
const char* state_colour(const std::string& state) {
  const auto s = control::safety_state_from(state);
  if (!s || control::is_fault(*s)) return "\033[1;31m";
  return control::safety_state_info(*s).flow == control::SafetyFlow::requested ? "\033[32m" : "\033[33m";
}

std::string watch_line(const json& j, bool colour) {
  std::string state = string_or_unknown(j, "state");
  char padded[24];
  std::snprintf(padded, sizeof padded, "%-14s", state.c_str());
  std::string shown = colour ? std::string(state_colour(state)) + padded + "\033[0m" : std::string(padded);
  // A latched state says so: it holds until the operator acknowledges it.
  const auto s = control::safety_state_from(state);
  if (s && control::is_latched(*s)) shown += " LATCHED";
  char out[640];
  std::snprintf(out, sizeof out, "%s %s %-10s level %9s  setpoint %9s  flow %12s  u %12s  faults %s  diag %s",
                wall_clock(j).c_str(), shown.c_str(), string_or_unknown(j, "mode").c_str(),
                mm_text(number_or_nan(j, "level_m")).c_str(), mm_text(number_or_nan(j, "setpoint_m")).c_str(),
                l_min_text(number_or_nan(j, "flow_m3_s")).c_str(), l_min_text(number_or_nan(j, "u_m3_s")).c_str(),
                faults_text(j).c_str(), diagnosis_brief(j).c_str());
  return out;
}

int run_watch(const std::string& path, std::uint64_t every, bool as_json, bool colour) {
  ipc::Client client(path);
  install_stop_handlers();
  SeqTracker seqs;
  std::uint64_t n = 0;
  std::string line;
  bool last_stopped = false;
  for (;;) {
    const auto r = client.read_line(line, std::nullopt, stop_check());
    if (r == ipc::LineReader::Result::interrupted) return sys::kExitOk;
    if (r == ipc::LineReader::Result::eof) {
      // tankd's last line after SIGTERM/SIGINT says "stopped": a clean stop.
      if (last_stopped) {
        std::fflush(stdout);
        std::fprintf(stderr, "tankctl: tankd stopped\n");
        return sys::kExitOk;
      }
      throw Failure(sys::kExitIo, "tankd closed the telemetry stream " + path);
    }
    if (r != ipc::LineReader::Result::line) continue;
    const json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      std::fprintf(stderr, "tankctl: not a telemetry line: %.120s\n", line.c_str());
      continue;
    }
    check_server_error(j);
    last_stopped = is_stopped_line(j);
    if (const auto skipped = seqs.see(j); skipped > 0) {
      std::fprintf(stderr, "tankctl: %llu telemetry lines lost before seq %llu\n",
                   static_cast<unsigned long long>(skipped), static_cast<unsigned long long>(*seqs.last));
    }
    // The stopped line is always shown: it is the last one.
    if (n++ % every != 0 && !last_stopped) continue;
    if (as_json) {
      std::fwrite(line.data(), 1, line.size(), stdout);
      std::fputc('\n', stdout);
    } else {
      std::printf("%s\n", watch_line(j, colour).c_str());
    }
    if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
      if (errno == EPIPE) return sys::kExitOk;  // e.g. piped into head
      throw Failure(sys::kExitIo, "write stdout: " + errno_text(errno));
    }
  }
}

struct WatchOptions {
  std::uint64_t every = 1;
  bool as_json = false;
  std::string colour = "auto";
};

}  // namespace

void add_watch(CLI::App& app, Commands& out) {
  auto* watch = app.add_subcommand("watch", "Print telemetry, one line per sample, until interrupted or tankd stops");
  auto o = std::make_shared<WatchOptions>();
  watch->add_option("--every", o->every, "Print every Nth sample")
      ->check(CLI::Validator([](const std::string& v) { return v.find_first_not_of("0123456789") == std::string::npos &&
                                                                  v.find_first_not_of('0') != std::string::npos
                                                              ? std::string()
                                                              : "must be an integer >= 1, got " + v; },
                             "N>=1"))
      ->capture_default_str();
  watch->add_flag("--json", o->as_json, "Print the raw telemetry lines (NDJSON) instead");
  watch->add_option("--color", o->colour, "Colour the state: auto (on a terminal, unless NO_COLOR is set), always, never")
      ->check(CLI::IsMember({"auto", "always", "never"}))
      ->capture_default_str();
  out.push_back({watch, [o](const Sockets& s) {
                   const char* no_color = std::getenv("NO_COLOR");
                   const bool use_colour =
                       o->colour == "always" || (o->colour == "auto" && ::isatty(STDOUT_FILENO) == 1 &&
                                                 (no_color == nullptr || *no_color == '\0'));
                   // A closed pipe (| head) ends watch quietly instead of killing it.
                   std::signal(SIGPIPE, SIG_IGN);
                   return run_watch(s.telemetry, o->every, o->as_json, use_colour);
                 }});
}

}  // namespace tank::tankctl
