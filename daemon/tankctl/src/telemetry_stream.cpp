#include "telemetry_stream.hpp"

#include <signal.h>

#include <csignal>

#include "format.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"

namespace tank::tankctl {

namespace {

volatile std::sig_atomic_t g_stop = 0;

extern "C" void on_stop_signal(int /*sig*/) { g_stop = 1; }

}  // namespace

void install_stop_handlers() {
  struct sigaction sa{};
  sa.sa_handler = &on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: poll() returns EINTR
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

bool stop_requested() noexcept { return g_stop != 0; }

const std::function<bool()>& stop_check() {
  static const std::function<bool()> check = [] { return stop_requested(); };
  return check;
}

void check_server_error(const json& j) {
  if (j.is_object() && j.contains("error") && !j.contains("seq")) {
    throw Failure(sys::kExitUnavailable,
                  "tankd: " + (j["error"].is_string() ? j["error"].get<std::string>() : j.dump()));
  }
}

bool is_stopped_line(const json& j) { return j.is_object() && string_or_unknown(j, "state") == "stopped"; }

std::uint64_t SeqTracker::see(const json& j) {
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

}  // namespace tank::tankctl
