// What systemd hears on the I/O thread's tick: READY=1 once the RT loop has
// run its first cycle, WATCHDOG=1 only while the loop makes progress (driven
// by its cycle counter, so a stuck loop with a healthy I/O thread is still
// caught), and the STATUS= line they carry.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "tank/control/safety.hpp"
#include "tank/daemon/notify.hpp"
#include "tank/daemon/rt_types.hpp"

namespace tank::daemon {

// STATUS=: "state=running mode=ftc level=0.4000 m setpoint=0.4000 m".
std::string notify_status(control::SafetyState state, const TelemetrySample& latest);

class Watchdog {
 public:
  explicit Watchdog(Notifier& notifier) : notifier_(notifier) {}

  // The "no progress" clock starts when the RT loop does, not at boot:
  // otherwise the first tick before the first cycle reported "no progress
  // for <uptime> ms".
  void start(std::int64_t now_ns) { last_ping_ns_ = now_ns; }
  // READY=1 with STATUS=`status()` the first time the loop has run a cycle.
  void ready_once(std::uint64_t cycles, const std::function<std::string()>& status);
  // WATCHDOG=1 when an interval has passed and `cycles` moved since the last
  // ping; withheld (and said once) while it does not.
  void tick(std::int64_t now_ns, std::uint64_t cycles);

 private:
  Notifier& notifier_;
  bool ready_sent_{false};
  std::int64_t last_ping_ns_{0};
  std::uint64_t ping_cycles_{0};
  bool withheld_{false};
};

}  // namespace tank::daemon
