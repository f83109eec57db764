// tankctl: the command-line client of tankd. Talks to the command socket (one
// JSON request line, one JSON response line) and reads the telemetry socket
// (NDJSON, one line per sample; see config/telemetry.schema.json).
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <ctime>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include "tank/cli/conventions.hpp"
#include "tank/config/config.hpp"
#include "tank/config/keys.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "tank/sys/exit_codes.hpp"

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

using namespace tank::sys;  // exit codes

constexpr int kResponseTimeoutMs = 5000;
constexpr std::size_t kMaxLineBytes = 16 * 1024 * 1024;

constexpr const char* kFooter = R"(Sockets:
  Defaults are /run/tankd/control.sock and /run/tankd/telemetry.sock; with
  TANKD_RUNTIME_DIR=DIR in the environment, DIR/control.sock and
  DIR/telemetry.sock. --control-socket / --telemetry-socket set either one;
  --socket sets the one the command uses (status, setpoint, mode, reload,
  inject-fault, clear-faults: control; watch, record: telemetry).

Exit status:
  0   success (watch, record: also when tankd stopped cleanly)
  1   tankd refused the command (its error is printed; reload: every problem)
  2   usage error (unknown command or option, bad arguments, bad JSON)
  69  tankd is not running (the socket is missing or nobody listens)
  74  I/O error (connection lost, no or malformed response, file errors)
  77  permission denied on the socket, or tankd does not authorize you

See tankctl(1).
)";

// Ends the command with an exit status and a message for stderr.
struct Failure {
  int code;
  std::string message;
};

volatile std::sig_atomic_t g_stop = 0;

extern "C" void on_stop_signal(int /*sig*/) { g_stop = 1; }

// SIGINT/SIGTERM end `watch` and `record` cleanly instead of killing them.
void install_stop_handlers() {
  struct sigaction sa{};
  sa.sa_handler = &on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: poll() returns EINTR
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

tank::sys::Fd connect_or_fail(const std::string& path) {
  try {
    return tank::ipc::connect_unix(path);
  } catch (const std::system_error& e) {
    const int err = e.code().value();
    const std::string what = "cannot connect to " + path + ": " + errno_text(err);
    switch (err) {
      case ENOENT:
      case ECONNREFUSED: throw Failure{kExitUnavailable, what + " (is tankd running?)"};
      case EACCES:
      case EPERM: throw Failure{kExitNoPerm, what};
      case ENAMETOOLONG: throw Failure{kExitUsage, what};
      default: throw Failure{kExitIo, what};
    }
  }
}

// Reads '\n'-terminated lines from a socket.
class LineReader {
 public:
  enum class Result { line, timeout, eof, interrupted };

  LineReader(int fd, std::string peer) : fd_(fd), peer_(std::move(peer)) {}

  // Waits at most until `deadline` (none: forever) for a whole line (without
  // its '\n') in `line`. SIGINT/SIGTERM give `interrupted`.
  Result next(std::string& line, std::optional<Clock::time_point> deadline) {
    for (;;) {
      if (const auto nl = buf_.find('\n', scanned_); nl != std::string::npos) {
        line.assign(buf_, 0, nl);
        buf_.erase(0, nl + 1);
        scanned_ = 0;
        return Result::line;
      }
      scanned_ = buf_.size();
      if (buf_.size() > kMaxLineBytes) throw Failure{kExitIo, peer_ + ": line longer than 16 MiB"};
      if (g_stop != 0) return Result::interrupted;
      int timeout_ms = -1;
      if (deadline) {
        const auto left = std::chrono::ceil<std::chrono::milliseconds>(*deadline - Clock::now()).count();
        if (left <= 0) return Result::timeout;
        timeout_ms = static_cast<int>(std::min<std::int64_t>(left, 1'000'000));
      }
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, timeout_ms);
      if (r < 0) {
        if (errno == EINTR) continue;
        throw Failure{kExitIo, "poll " + peer_ + ": " + errno_text(errno)};
      }
      if (r == 0) continue;  // re-checks the deadline
      char chunk[65536];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n > 0) {
        buf_.append(chunk, static_cast<std::size_t>(n));
      } else if (n == 0) {
        return Result::eof;
      } else if (errno != EINTR && errno != EAGAIN) {
        throw Failure{kExitIo, "read " + peer_ + ": " + errno_text(errno)};
      }
    }
  }

  // Bytes of an unfinished line (when the stream ended).
  std::size_t partial_bytes() const noexcept { return buf_.size(); }

 private:
  int fd_;
  std::string peer_;
  std::string buf_;
  std::size_t scanned_{0};
};

void send_all(int fd, std::string_view data, const std::string& peer) {
  while (!data.empty()) {
    const ssize_t n = ::send(fd, data.data(), data.size(), MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Failure{kExitIo, "write " + peer + ": " + errno_text(errno)};
    }
    data.remove_prefix(static_cast<std::size_t>(n));
  }
}

// One request, one response line, parsed (ok:false is returned as it is).
json request_raw(const std::string& path, const json& req) {
  tank::sys::Fd fd = connect_or_fail(path);
  send_all(fd.get(), req.dump() + "\n", path);
  LineReader reader(fd.get(), path);
  std::string line;
  switch (reader.next(line, Clock::now() + std::chrono::milliseconds(kResponseTimeoutMs))) {
    case LineReader::Result::line: break;
    case LineReader::Result::timeout:
      throw Failure{kExitIo, "no response from tankd on " + path + " within " +
                                 std::to_string(kResponseTimeoutMs / 1000) + " s"};
    case LineReader::Result::eof: throw Failure{kExitIo, "tankd closed " + path + " without a response"};
    case LineReader::Result::interrupted: throw Failure{kExitIo, "interrupted"};
  }
  json resp = json::parse(line, nullptr, false);
  if (resp.is_discarded() || !resp.is_object() || !resp.contains("ok") || !resp["ok"].is_boolean()) {
    throw Failure{kExitIo, "malformed response from tankd: " + line.substr(0, 200)};
  }
  return resp;
}

// One request, one response; ok:false becomes a Failure.
json request(const std::string& path, const json& req) {
  json resp = request_raw(path, req);
  if (!resp["ok"].get<bool>()) {
    const std::string error =
        resp.contains("error") && resp["error"].is_string() ? resp["error"].get<std::string>() : resp.dump();
    throw Failure{error.find("not authorized") != std::string::npos ? kExitNoPerm : kExitRefused,
                  "tankd: " + error};
  }
  return resp;
}

int run_command(const std::string& path, const json& req) {
  const json resp = request(path, req);
  std::printf("%s\n", resp.dump(2).c_str());
  return kExitOk;
}

// --- presentation ------------------------------------------------------------

std::string fmt_string(const json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_string()) return "?";
  return j[key].get<std::string>();
}

std::string fmt_faults(const json& j) {
  if (!j.contains("faults") || !j["faults"].is_array()) return "?";
  std::string out;
  for (const auto& f : j["faults"]) {
    if (!out.empty()) out += ',';
    out += f.is_string() ? f.get<std::string>() : f.dump();
  }
  return out.empty() ? "-" : out;
}


double number_or_nan(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return std::nan("");
  return j[key].get<double>();
}

std::string fmt(const char* format, double v) {
  if (!std::isfinite(v)) return "-";
  char out[64];
  std::snprintf(out, sizeof out, format, v);
  return out;
}

std::string mm(double m) { return fmt("%.1f mm", m * 1e3); }
std::string l_min(double m3_s) { return fmt("%.2f L/min", m3_s * 6e4); }

std::string duration_text(double s) {
  if (!std::isfinite(s) || s < 0) return "-";
  const auto total = static_cast<long long>(s);
  const long long d = total / 86400;
  const long long h = total % 86400 / 3600;
  const long long m = total % 3600 / 60;
  const long long sec = total % 60;
  char out[64];
  if (d > 0) {
    std::snprintf(out, sizeof out, "%lldd %02lldh %02lldm %02llds", d, h, m, sec);
  } else if (h > 0) {
    std::snprintf(out, sizeof out, "%lldh %02lldm %02llds", h, m, sec);
  } else if (m > 0) {
    std::snprintf(out, sizeof out, "%lldm %02llds", m, sec);
  } else {
    std::snprintf(out, sizeof out, "%.1f s", s);
  }
  return out;
}

// The controller's fault detection and estimate (status's `fault` object and
// `delta_hat`), in an operator's units; "-" when this tankd reports none.
std::string fault_estimate_text(const json& st) {
  const bool has_fault = st.contains("fault") && st["fault"].is_object();
  const bool has_delta = st.contains("delta_hat") && st["delta_hat"].is_number();
  if (!has_fault && !has_delta) return "- (this tankd reports none)";
  std::string out;
  if (has_fault) {
    const json& f = st["fault"];
    if (f.value("detected", false)) {
      out = "DETECTED since t = " + fmt("%.1f", number_or_nan(f, "since_s")) + " s: lost " +
            l_min(number_or_nan(f, "lost_flow_m3_s")) + ", apparent alpha " +
            fmt("%.2f", number_or_nan(f, "alpha_apparent"));
    } else {
      out = "none detected";
    }
  }
  if (has_delta) {
    // Rounded first, so that an estimate of -1e-9 m/s reads +0.000, not -0.000.
    double mm_s = std::round(st["delta_hat"].get<double>() * 1e6) / 1e3;
    if (mm_s == 0.0) mm_s = 0.0;
    out += (out.empty() ? "" : "; ") + std::string("estimate ") + fmt("%+.3f", mm_s) + " mm/s";
  }
  return out;
}

// `tankctl status` without --json: what an operator looks at first.
std::string status_summary(const json& st) {
  std::string o;
  auto row = [&o](const char* name, const std::string& value) {
    char head[16];
    std::snprintf(head, sizeof head, "%-10s", name);
    o += head;
    o += value;
    o += '\n';
  };
  auto str = [&st](const char* key) { return fmt_string(st, key); };
  row("state", str("state"));
  row("mode", str("mode"));
  row("level", mm(number_or_nan(st, "level_m")) + "   setpoint " + mm(number_or_nan(st, "setpoint_m")));
  row("flow", l_min(number_or_nan(st, "flow_m3_s")));
  row("fault", fault_estimate_text(st));
  const json lat = st.value("latency_us", json::object());
  row("latency", "p50 " + fmt("%.0f", number_or_nan(lat, "p50")) + " us, p99 " + fmt("%.0f", number_or_nan(lat, "p99")) +
                     " us, max " + fmt("%.0f", number_or_nan(lat, "max")) + " us (period " +
                     fmt("%.0f", number_or_nan(st, "period_ms")) + " ms)");
  row("overruns", fmt("%.0f", number_or_nan(st, "overruns")) + " in " + fmt("%.0f", number_or_nan(st, "cycles")) +
                      " cycles");
  row("uptime", duration_text(number_or_nan(st, "uptime_s")));
  const bool rt = st.value("rt", false);
  row("rt", std::string(rt ? "yes" : "NO") + " (" + str("rt_detail") + ")");
  row("driver", str("driver"));
  if (st.contains("telemetry") && st["telemetry"].is_object()) {
    const json& t = st["telemetry"];
    row("telemetry", fmt("%.0f", number_or_nan(t, "clients")) + " client(s), " +
                         fmt("%.0f", number_or_nan(t, "lines_lost")) + " line(s) lost");
  }
  row("config", str("config"));
  return o;
}

int run_status(const std::string& path, bool as_json) {
  const json resp = request(path, json{{"cmd", "status"}});
  const json st = resp.value("status", json::object());
  if (as_json) {
    std::printf("%s\n", st.dump(2).c_str());
  } else {
    std::fputs(status_summary(st).c_str(), stdout);
  }
  return kExitOk;
}

int run_reload(const std::string& path) {
  const json resp = request_raw(path, json{{"cmd", "reload"}});
  const std::string config = resp.value("config", std::string("the configuration"));
  if (!resp["ok"].get<bool>()) {
    if (resp.contains("problems") && resp["problems"].is_array()) {
      std::fprintf(stderr, "tankctl: reload rejected: %s is invalid; tankd keeps the running configuration:\n",
                   config.c_str());
      for (const auto& p : resp["problems"]) {
        std::fprintf(stderr, "  %s\n", p.is_string() ? p.get<std::string>().c_str() : p.dump().c_str());
      }
      return kExitRefused;
    }
    const std::string error = resp.value("error", resp.dump());
    throw Failure{error.find("not authorized") != std::string::npos ? kExitNoPerm : kExitRefused, "tankd: " + error};
  }
  const json applied = resp.value("applied", json::array());
  const json restart = resp.value("restart_required", json::array());
  auto change = [](const json& c) {
    return "  " + c.value("key", std::string("?")) + ": " + c.value("old", json()).dump() + " -> " +
           c.value("new", json()).dump();
  };
  if (applied.empty() && restart.empty()) {
    std::printf("reload: %s is valid; nothing changed\n", config.c_str());
    return kExitOk;
  }
  std::printf("reload applied from %s\n", config.c_str());
  if (!applied.empty()) {
    std::printf("changed now:\n");
    for (const auto& c : applied) std::printf("%s\n", change(c).c_str());
  }
  if (!restart.empty()) {
    std::printf("changed in the file, but take effect only after 'systemctl restart tankd':\n");
    for (const auto& c : restart) std::printf("%s\n", change(c).c_str());
  }
  return kExitOk;
}

// A telemetry line of the server's own ("too many clients").
void check_server_error(const json& j) {
  if (j.is_object() && j.contains("error") && !j.contains("seq")) {
    throw Failure{kExitUnavailable, "tankd: " + (j["error"].is_string() ? j["error"].get<std::string>() : j.dump())};
  }
}

// Tracks seq across lines; returns how many were skipped before this one.
struct SeqTracker {
  std::optional<std::uint64_t> last;
  std::uint64_t gaps{0};
  std::uint64_t missing{0};
  std::optional<std::uint64_t> first_gap_after;

  std::uint64_t see(const json& j) {
    if (!j.is_object() || !j.contains("seq") || !j["seq"].is_number_unsigned()) return 0;
    const auto seq = j["seq"].get<std::uint64_t>();
    std::uint64_t skipped = 0;
    if (last && seq != *last + 1) {
      skipped = seq > *last ? seq - *last - 1 : 0;
      ++gaps;
      missing += skipped;
      if (!first_gap_after) first_gap_after = *last;
    }
    last = seq;
    return skipped;
  }
};

// Local wall-clock time of a telemetry line's `wall` (Unix seconds).
std::string wall_clock(const json& j) {
  const double wall = number_or_nan(j, "wall");
  if (!std::isfinite(wall)) return "--:--:--.---";
  const auto secs = static_cast<std::time_t>(std::floor(wall));
  const int ms = static_cast<int>((wall - std::floor(wall)) * 1000.0);
  std::tm tm{};
  ::localtime_r(&secs, &tm);
  char out[32];
  std::snprintf(out, sizeof out, "%02d:%02d:%02d.%03d", tm.tm_hour, tm.tm_min, tm.tm_sec, std::min(ms, 999));
  return out;
}

// ANSI colour of a safety state: green running, red a fault, yellow the rest.
const char* state_colour(const std::string& state) {
  if (state == "running") return "\033[32m";
  if (state == "startup" || state == "stopped") return "\033[33m";
  return "\033[1;31m";
}

std::string watch_line(const json& j, bool colour) {
  std::string state = fmt_string(j, "state");
  char padded[24];
  std::snprintf(padded, sizeof padded, "%-14s", state.c_str());
  std::string shown = colour ? std::string(state_colour(state)) + padded + "\033[0m" : std::string(padded);
  char out[512];
  std::snprintf(out, sizeof out, "%s %s %-10s level %9s  setpoint %9s  flow %12s  u %12s  faults %s",
                wall_clock(j).c_str(), shown.c_str(), fmt_string(j, "mode").c_str(), mm(number_or_nan(j, "x")).c_str(),
                mm(number_or_nan(j, "xref")).c_str(), l_min(number_or_nan(j, "flow")).c_str(),
                l_min(number_or_nan(j, "u")).c_str(), fmt_faults(j).c_str());
  return out;
}

bool is_stopped_line(const json& j) { return j.is_object() && fmt_string(j, "state") == "stopped"; }

int run_watch(const std::string& path, std::uint64_t every, bool as_json, bool colour) {
  tank::sys::Fd fd = connect_or_fail(path);
  install_stop_handlers();
  LineReader reader(fd.get(), path);
  SeqTracker seqs;
  std::uint64_t n = 0;
  std::string line;
  bool last_stopped = false;
  for (;;) {
    const auto r = reader.next(line, std::nullopt);
    if (r == LineReader::Result::interrupted) return kExitOk;
    if (r == LineReader::Result::eof) {
      // tankd's last line after SIGTERM/SIGINT says "stopped": a clean stop.
      if (last_stopped) {
        std::fflush(stdout);
        std::fprintf(stderr, "tankctl: tankd stopped\n");
        return kExitOk;
      }
      throw Failure{kExitIo, "tankd closed the telemetry stream " + path};
    }
    if (r != LineReader::Result::line) continue;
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
      if (errno == EPIPE) return kExitOk;  // e.g. piped into head
      throw Failure{kExitIo, "write stdout: " + errno_text(errno)};
    }
  }
}

// FILE "-" is stdout (the summary then goes to stderr). Without a duration
// it records until SIGINT/SIGTERM or until tankd stops.
int run_record(const std::string& path, const std::string& file, std::optional<double> duration_s) {
  tank::sys::Fd fd = connect_or_fail(path);
  const bool to_stdout = file == "-";
  std::FILE* out = to_stdout ? stdout : std::fopen(file.c_str(), "w");
  if (out == nullptr) throw Failure{kExitIo, "cannot open " + file + ": " + errno_text(errno)};
  const std::string shown = to_stdout ? std::string("stdout") : file;
  std::FILE* report = to_stdout ? stderr : stdout;
  auto close_out = [&]() { return to_stdout ? std::fflush(out) : std::fclose(out); };
  install_stop_handlers();
  const auto start = Clock::now();
  std::optional<Clock::time_point> deadline;
  if (duration_s) {
    deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(*duration_s));
  }
  LineReader reader(fd.get(), path);
  SeqTracker seqs;
  std::uint64_t lines = 0;
  std::uint64_t malformed = 0;
  std::string line;
  std::string end_note;
  bool stream_lost = false;
  bool last_stopped = false;
  try {
    for (;;) {
      const auto r = reader.next(line, deadline);
      if (r == LineReader::Result::timeout) break;
      if (r == LineReader::Result::interrupted) {
        end_note = " (interrupted)";
        break;
      }
      if (r == LineReader::Result::eof) {
        if (last_stopped) {
          end_note = " (tankd stopped)";
        } else {
          end_note = " (tankd closed the stream early)";
          stream_lost = true;
        }
        break;
      }
      const json j = json::parse(line, nullptr, false);
      if (j.is_discarded() || !j.is_object()) {
        ++malformed;
        last_stopped = false;
      } else {
        check_server_error(j);
        seqs.see(j);
        last_stopped = is_stopped_line(j);
      }
      line.push_back('\n');
      if (std::fwrite(line.data(), 1, line.size(), out) != line.size()) {
        throw Failure{kExitIo, "write " + shown + ": " + errno_text(errno)};
      }
      ++lines;
    }
  } catch (...) {
    close_out();
    throw;
  }
  if (close_out() != 0) throw Failure{kExitIo, "write " + shown + ": " + errno_text(errno)};

  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::fprintf(report, "recorded %llu lines in %.1f s to %s%s\n", static_cast<unsigned long long>(lines), elapsed,
               shown.c_str(), end_note.c_str());
  if (seqs.gaps == 0) {
    std::fprintf(report, "seq gaps: none\n");
  } else {
    std::fprintf(report, "seq gaps: %llu (%llu lines missing, first after seq %llu)\n",
                 static_cast<unsigned long long>(seqs.gaps), static_cast<unsigned long long>(seqs.missing),
                 static_cast<unsigned long long>(*seqs.first_gap_after));
  }
  if (malformed > 0) std::fprintf(report, "malformed lines: %llu\n", static_cast<unsigned long long>(malformed));
  if (stream_lost) {
    throw Failure{kExitIo, "telemetry stream " + path + " ended" +
                               (duration_s ? " before the duration was over" : " without tankd's stopped line")};
  }
  return kExitOk;
}

std::string runtime_dir() {
  const char* dir = std::getenv("TANKD_RUNTIME_DIR");
  if (dir != nullptr && *dir != '\0') {
    std::string d = dir;
    while (d.size() > 1 && d.back() == '/') d.pop_back();
    return d;
  }
  return "/run/tankd";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tankctl: control and watch tankd, the water tank level controller"};
  tank::cli::apply_conventions(app, "tankctl");
  app.footer(kFooter);
  app.require_subcommand(1);
  app.fallthrough();  // global options may also follow the command

  const std::string dir = runtime_dir();
  std::string control_socket = dir + "/control.sock";
  std::string telemetry_socket = dir + "/telemetry.sock";
  std::string socket_override;
  app.add_option("--socket", socket_override, "Socket of the command's own kind (overrides the two below)");
  app.add_option("--control-socket", control_socket, "Command socket")->capture_default_str();
  app.add_option("--telemetry-socket", telemetry_socket, "Telemetry socket")->capture_default_str();

  auto* status = app.add_subcommand("status", "Print tankd's status: state, mode, level, flow, latency, uptime");
  bool status_json = false;
  status->add_flag("--json", status_json, "Print the status object as JSON instead");

  auto* reload = app.add_subcommand("reload", "Re-read tankd's config file; print what changed, or every problem");

  auto* watch = app.add_subcommand("watch", "Print telemetry, one line per sample, until interrupted or tankd stops");
  std::uint64_t every = 1;
  watch->add_option("--every", every, "Print every Nth sample")
      ->check(CLI::Validator([](const std::string& v) { return v.find_first_not_of("0123456789") == std::string::npos &&
                                                                  v.find_first_not_of('0') != std::string::npos
                                                              ? std::string()
                                                              : "must be an integer >= 1, got " + v; },
                             "N>=1"))
      ->capture_default_str();
  bool watch_json = false;
  watch->add_flag("--json", watch_json, "Print the raw telemetry lines (NDJSON) instead");
  std::string colour = "auto";
  watch->add_option("--color", colour, "Colour the state: auto (on a terminal, unless NO_COLOR is set), always, never")
      ->check(CLI::IsMember({"auto", "always", "never"}))
      ->capture_default_str();

  auto* record = app.add_subcommand("record", "Write raw telemetry (NDJSON) to FILE (- for stdout) until interrupted");
  std::string record_file;
  std::optional<double> duration_s;
  record->add_option("FILE", record_file, "Output file, or - for stdout")->required();
  record->add_option("--duration", duration_s, "Stop after this many seconds (default: until SIGINT/SIGTERM)")
      ->check(CLI::Validator(
          [](const std::string& v) {
            char* end = nullptr;
            const double d = std::strtod(v.c_str(), &end);
            return end != v.c_str() && *end == '\0' && std::isfinite(d) && d > 0.0
                       ? std::string()
                       : "must be a number of seconds > 0, got " + v;
          },
          "S>0"));

  auto* setpoint = app.add_subcommand("setpoint", "Set the level setpoint [m]");
  double setpoint_m = 0.0;
  setpoint->add_option("VALUE", setpoint_m, "Setpoint in metres")->required();

  auto* mode = app.add_subcommand("mode", "Select the control law");
  std::string mode_name;
  const std::vector<std::string> modes(tank::config::control_mode_names().begin(),
                                       tank::config::control_mode_names().end());
  mode->add_option("MODE", mode_name, "nominal, ftc or active_ftc")->required()->check(CLI::IsMember(modes));

  auto* inject = app.add_subcommand("inject-fault", "Inject a plant fault (simulated driver only)");
  std::string fault_text;
  inject->add_option("JSON", fault_text,
                     R"(Fault object as in a scenario, e.g. '{"type":"leak","area_m2":5e-6,"start_s":0}')")
      ->required();

  auto* clear = app.add_subcommand("clear-faults", "Remove every injected fault");

  auto* dbc = app.add_subcommand("dbc", "Print the DBC of the rig's CAN frames for a config's IDs");
  std::string dbc_config;
  dbc->add_option("--config", dbc_config, "config file whose driver.socketcan IDs to use (default: the defaults)");

  if (const auto rc = tank::cli::parse(app, argc, argv)) return *rc;

  const std::string& control_path = socket_override.empty() ? control_socket : socket_override;
  const std::string& telemetry_path = socket_override.empty() ? telemetry_socket : socket_override;

  try {
    if (*status) return run_status(control_path, status_json);
    if (*reload) return run_reload(control_path);
    if (*watch) {
      const char* no_color = std::getenv("NO_COLOR");
      const bool use_colour = colour == "always" || (colour == "auto" && ::isatty(STDOUT_FILENO) == 1 &&
                                                     (no_color == nullptr || *no_color == '\0'));
      // A closed pipe (| head) ends watch quietly instead of killing it.
      std::signal(SIGPIPE, SIG_IGN);
      return run_watch(telemetry_path, every, watch_json, use_colour);
    }
    if (*record) return run_record(telemetry_path, record_file, duration_s);
    if (*setpoint) {
      if (!std::isfinite(setpoint_m)) throw Failure{kExitUsage, "setpoint must be a finite number"};
      return run_command(control_path, json{{"cmd", "set_setpoint"}, {"value", setpoint_m}});
    }
    if (*mode) return run_command(control_path, json{{"cmd", "set_mode"}, {"value", mode_name}});
    if (*inject) {
      json fault = json::parse(fault_text, nullptr, false);
      if (fault.is_discarded() || !fault.is_object()) {
        throw Failure{kExitUsage, "inject-fault: JSON must be one object, got: " + fault_text};
      }
      return run_command(control_path, json{{"cmd", "inject_fault"}, {"fault", std::move(fault)}});
    }
    if (*clear) return run_command(control_path, json{{"cmd", "clear_faults"}});
    if (*dbc) {
      tank::config::Config c;
      if (!dbc_config.empty()) {
        try {
          c = tank::config::load_config(dbc_config);
        } catch (const tank::config::ConfigError& e) {
          for (const auto& p : e.problems()) std::fprintf(stderr, "tankctl: %s\n", p.c_str());
          return kExitConfig;
        }
      }
      const auto& sc = c.driver.socketcan;
      std::fputs(tank::drivers::can::generate_dbc({sc.level_sensor_id, sc.pump_command_id, sc.pump_status_id}).c_str(),
                 stdout);
      return kExitOk;
    }
  } catch (const Failure& f) {
    std::fflush(stdout);
    std::fprintf(stderr, "tankctl: %s\n", f.message.c_str());
    return f.code;
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "tankctl: %s\n", e.what());
    return kExitIo;
  }
  return kExitUsage;
}
