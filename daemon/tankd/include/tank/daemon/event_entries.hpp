// The journal entries of the diagnosis's events (fault_isolated,
// acknowledged), of the experiments, and what the I/O thread knows of the latched safety state, as
// pure functions of the RT loop's events: the event log writes them, the
// acknowledge command's answer is built from them, and tests read them
// without a journal.
#pragma once

#include <optional>
#include <string>

#include <spdlog/spdlog.h>

#include "tank/control/diagnosis_types.hpp"
#include "tank/control/safety.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/journal.hpp"
#include "tank/daemon/rt_types.hpp"

namespace tank::daemon {

// One log line: its level, its TANKD_* fields, its message.
struct EventEntry {
  spdlog::level::level_enum level{spdlog::level::info};
  journal::Fields fields;
  std::string message;
};

// TANKD_EVENT=fault_isolated: the class, its magnitude in an operator's units
// and the sensor check.
EventEntry fault_isolated_entry(const LoopEvent& e);
// TANKD_EVENT=acknowledged: the state the operator released.
EventEntry acknowledged_entry(const LoopEvent& e);
// TANKD_EVENT=experiment: an experiment started, or ended and how (a safety
// state's abort names the state), TANKD_EXPERIMENT_RUN its number.
EventEntry experiment_entry(const LoopEvent& e);

// The latched state as the I/O thread sees it from the loop's events, in ring
// order: entered by a transition into a latched state, released by the
// loop's acknowledged event or an applied acknowledge. The RT loop's own
// SafetyLayer is not readable from this thread.
class LatchTracker {
 public:
  // Every event, in the order drained.
  void see(const LoopEvent& e);
  // The outcome of an acknowledge, from its command_applied or
  // command_rejected event after see(e); `now` is the loop's state. What it
  // reports released is then forgotten.
  AcknowledgeOutcome take_outcome(const LoopEvent& e, control::SafetyState now);
  std::optional<control::SafetyState> latched() const noexcept { return latched_; }

 private:
  std::optional<control::SafetyState> latched_;
  std::optional<control::SafetyState> released_;      // by the latest acknowledged event
  std::optional<control::FaultClass> released_class_;
};

}  // namespace tank::daemon
