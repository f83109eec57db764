#include "watchdog.hpp"

#include <cstdio>

#include <spdlog/spdlog.h>

namespace tank::daemon {

std::string notify_status(control::SafetyState state, const TelemetrySample& latest) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "state=%s mode=%s level=%.4f m setpoint=%.4f m", control::to_string(state),
                control::to_string(latest.mode), latest.level_m, latest.setpoint_m);
  return buf;
}

void Watchdog::ready_once(std::uint64_t cycles, const std::function<std::string()>& status) {
  if (ready_sent_ || cycles == 0) return;
  notifier_.ready(status());
  ready_sent_ = true;
  spdlog::info("ready: the RT loop runs");
}

void Watchdog::tick(std::int64_t now_ns, std::uint64_t cycles) {
  const std::int64_t wd = notifier_.watchdog_interval_ns();
  if (wd <= 0 || now_ns - last_ping_ns_ < wd) return;
  if (cycles != ping_cycles_) {
    notifier_.watchdog();
    ping_cycles_ = cycles;
    last_ping_ns_ = now_ns;
    if (withheld_) spdlog::info("RT loop progressing again: watchdog pings resumed");
    withheld_ = false;
  } else if (!withheld_) {
    spdlog::error("RT loop made no progress for {} ms: withholding the watchdog ping", (now_ns - last_ping_ns_) / 1000000);
    withheld_ = true;
  }
}

}  // namespace tank::daemon
