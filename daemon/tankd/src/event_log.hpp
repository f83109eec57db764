// The RT loop's events, drained from their ring on the I/O thread and written
// to the journal (journal.hpp's fields): safety transitions, overruns (at
// most one warning per window), commands the loop applied or rejected, fault
// detection and isolation, acknowledgements, babbling on the bus.
#pragma once

#include <cstdint>
#include <functional>
#include <utility>

#include "tank/config/config.hpp"
#include "tank/control/safety.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/event_entries.hpp"
#include "tank/daemon/journal.hpp"
#include "tank/daemon/rate_limit.hpp"
#include "tank/daemon/rt_loop.hpp"
#include "tank/daemon/rt_types.hpp"
#include "tank/daemon/spsc_ring.hpp"
#include "tank/drivers/driver.hpp"

namespace tank::daemon {

class EventLog {
 public:
  static constexpr std::int64_t kOverrunLogIntervalNs = 5'000'000'000;

  // `config` is the running configuration (a reload changes it in place);
  // `on_state_changed` hears each safety transition after it is logged.
  EventLog(SpscRing<LoopEvent>& ring, const config::Config& config, const drivers::Driver& driver,
           const RtLoop& loop, std::function<void(control::SafetyState)> on_state_changed);

  // Hears the answer to each acknowledge the loop applied or rejected (the
  // control socket's awaiting request gets it).
  void set_on_acknowledge(std::function<void(const CommandResult&)> f) { on_acknowledge_ = std::move(f); }

  // Logs every event in the ring.
  void drain();
  // Logs the overruns held back once their window has ended (each I/O tick).
  void poll(std::int64_t now_ns);
  // Logs what is held back, window or not (at the stop).
  void flush(std::int64_t now_ns);

 private:
  void log(const LoopEvent& e);
  void log_babbling(const LoopEvent& e);
  void log_acknowledge(const LoopEvent& e, const journal::Fields& f);
  void log_overrun(const WindowedCount::Report& r);
  void log_commands_suppressed(const SourceLogLimiter::Suppressed& s);

  SpscRing<LoopEvent>& ring_;
  const config::Config& config_;
  const drivers::Driver& driver_;
  const RtLoop& loop_;
  std::function<void(control::SafetyState)> on_state_changed_;
  std::function<void(const CommandResult&)> on_acknowledge_;
  LatchTracker latches_;
  WindowedCount overrun_log_{kOverrunLogIntervalNs};
  // The loop's "command ... applied/rejected" entries (all sources as one:
  // the loop does not know the peer); the acknowledge and every safety and
  // fault entry are never limited.
  SourceLogLimiter command_log_{kCommandLogBurst, kCommandLogWindowNs, 2};
  std::uint64_t last_overrun_cycle_{0};
};

}  // namespace tank::daemon
