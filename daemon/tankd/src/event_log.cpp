#include "event_log.hpp"

#include <cmath>
#include <string>
#include <utility>

#include <spdlog/spdlog.h>

#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/event_entries.hpp"
#include "tank/daemon/journal.hpp"
#include "tank/sys/clock.hpp"

namespace tank::daemon {

namespace {

namespace lvl = spdlog::level;

const char* command_name(RtCommand::Type t) {
  switch (t) {
    case RtCommand::Type::set_setpoint: return "set_setpoint";
    case RtCommand::Type::set_mode: return "set_mode";
    case RtCommand::Type::set_params: return "set_params";
    case RtCommand::Type::inject_fault: return "inject_fault";
    case RtCommand::Type::clear_faults: return "clear_faults";
    case RtCommand::Type::stall_loop: return "stall_loop";
    case RtCommand::Type::acknowledge: return "acknowledge";
  }
  return "unknown";
}

// The magnitude of an isolated class in an operator's units, and its field.
struct Magnitude {
  std::string text;
  const char* field{nullptr};  // TANKD_<field>, or none
  std::string value;
};

Magnitude magnitude_of(control::FaultClass c, double v) {
  using control::FaultClass;
  switch (c) {
    case FaultClass::pump: return {fmt::format("alpha {:.2f}", v), "ALPHA", fmt::format("{:.4f}", v)};
    case FaultClass::leak:
    case FaultClass::pump_or_leak:
      return {fmt::format("lost flow {:.3g} L/min", v * 6.0e4), "LEAK_FLOW_M3_S", fmt::format("{:.6g}", v)};
    case FaultClass::sensor:
      return {fmt::format("offset {:+.1f} mm", v * 1e3), "SENSOR_OFFSET_M", fmt::format("{:.6g}", v)};
    case FaultClass::unknown: return {"no structured residual explains it", nullptr, {}};
    case FaultClass::none: break;
  }
  return {"nothing isolated", nullptr, {}};
}

}  // namespace

EventEntry fault_isolated_entry(const LoopEvent& e) {
  EventEntry out;
  out.level = lvl::warn;
  journal::Fields& f = out.fields;
  f.event = journal::kFaultIsolated;
  f.cycle = e.cycle;
  f.extra = {{"FAULT_CLASS", control::to_string(e.fault_class)}, {"SENSOR_CHECK", control::to_string(e.sensor_verdict)}};
  const Magnitude m = magnitude_of(e.fault_class, e.value_a);
  if (m.field != nullptr && std::isfinite(e.value_a)) f.extra.emplace_back(m.field, m.value);
  if (std::isfinite(e.value_b)) f.extra.emplace_back("ISOLATION_DELAY_S", fmt::format("{:.3f}", e.value_b));
  std::string text = fmt::format("diagnosis: {} fault isolated (cycle {})", control::to_string(e.fault_class), e.cycle);
  if (m.field == nullptr || std::isfinite(e.value_a)) text += ": " + m.text;
  if (e.sensor_verdict != control::SensorVerdict::ok) {
    text += fmt::format(", sensor check {}", control::to_string(e.sensor_verdict));
  }
  if (std::isfinite(e.value_b)) text += fmt::format(", {:.1f} s after its onset", e.value_b);
  out.message = std::move(text);
  return out;
}

EventEntry acknowledged_entry(const LoopEvent& e) {
  EventEntry out;
  out.level = lvl::info;
  journal::Fields& f = out.fields;
  f.event = journal::kAcknowledged;
  f.from = control::to_string(e.from);
  f.cycle = e.cycle;
  f.extra = {{"FAULT_CLASS", control::to_string(e.fault_class)}};
  out.message = fmt::format("safety: {} released by the operator's acknowledgement (cycle {}; fault class {} cleared); "
                            "the next cycles judge afresh",
                            f.from, e.cycle, control::to_string(e.fault_class));
  return out;
}

EventEntry experiment_entry(const LoopEvent& e) {
  EventEntry out;
  journal::Fields& f = out.fields;
  f.event = journal::kExperiment;
  f.cycle = e.cycle;
  f.extra = {{"EXPERIMENT_RUN", std::to_string(e.count)}};
  if (e.type == LoopEvent::Type::experiment_started) {
    out.level = lvl::info;
    f.result = "started";
    out.message = fmt::format("experiment {} started (cycle {}): {} s, faults {}", e.count, e.cycle, e.value_a,
                              e.value_b != 0.0 ? "emulated by tankd" : "none or played by the simulated plant");
    return out;
  }
  f.result = experiment::to_string(e.experiment_end);
  out.level = e.experiment_end == experiment::ExperimentEnd::completed ? lvl::info : lvl::warn;
  std::string how(f.result);
  if (e.experiment_end == experiment::ExperimentEnd::aborted_safety) {
    how += fmt::format(" by the safety state {}", control::to_string(e.to));
    f.state = control::to_string(e.to);
  }
  out.message = fmt::format("experiment {} ended (cycle {}, {:.3f} s into it): {}; setpoint and law back to the "
                            "configuration's, emulations cleared",
                            e.count, e.cycle, e.value_a, how);
  return out;
}

void LatchTracker::see(const LoopEvent& e) {
  if (e.type == LoopEvent::Type::state_changed && control::is_latched(e.to)) {
    latched_ = e.to;
    released_.reset();
    released_class_.reset();
  } else if (e.type == LoopEvent::Type::acknowledged) {
    released_ = control::is_latched(e.from) ? std::optional(e.from) : latched_;
    released_class_ = e.fault_class;
    latched_.reset();
  } else if (e.type == LoopEvent::Type::command_applied && e.command == RtCommand::Type::acknowledge) {
    if (!released_) released_ = latched_;
    latched_.reset();
  } else if (e.type == LoopEvent::Type::command_rejected && e.command == RtCommand::Type::acknowledge) {
    latched_.reset();  // the loop held nothing latched, whatever this thread saw
  }
}

AcknowledgeOutcome LatchTracker::take_outcome(const LoopEvent& e, control::SafetyState now) {
  AcknowledgeOutcome o;
  o.released = e.type == LoopEvent::Type::command_applied;
  o.cycle = e.cycle;
  o.state = now;
  if (o.released) {
    o.released_state = released_;
    o.fault_class = released_class_;
  }
  released_.reset();  // the next acknowledge releases what is latched after this one
  released_class_.reset();
  return o;
}

EventLog::EventLog(SpscRing<LoopEvent>& ring, const config::Config& config, const drivers::Driver& driver,
                   const RtLoop& loop, std::function<void(control::SafetyState)> on_state_changed)
    : ring_(ring), config_(config), driver_(driver), loop_(loop), on_state_changed_(std::move(on_state_changed)) {}

void EventLog::drain() {
  LoopEvent e;
  while (ring_.pop(e)) log(e);
}

void EventLog::poll(std::int64_t now_ns) {
  if (const auto held = overrun_log_.poll(now_ns)) log_overrun(*held);
  command_log_.poll(now_ns, [this](const SourceLogLimiter::Suppressed& s) { log_commands_suppressed(s); });
}

void EventLog::flush(std::int64_t now_ns) {
  if (const auto held = overrun_log_.flush(now_ns)) log_overrun(*held);
  command_log_.flush(now_ns, [this](const SourceLogLimiter::Suppressed& s) { log_commands_suppressed(s); });
}

void EventLog::log(const LoopEvent& e) {
  latches_.see(e);
  switch (e.type) {
    case LoopEvent::Type::state_changed: {
      journal::Fields f;
      f.event = journal::kSafetyTransition;
      f.state = control::to_string(e.to);
      f.from = control::to_string(e.from);
      f.cycle = e.cycle;
      if (e.to == control::SafetyState::running) {
        journal::log_event(lvl::info, f, fmt::format("safety: {} -> {} (cycle {})", f.from, f.state, e.cycle));
      } else {
        journal::log_event(lvl::warn, f,
                           fmt::format("safety: {} -> {} (cycle {}): pump flow 0", f.from, f.state, e.cycle));
      }
      if (on_state_changed_) on_state_changed_(e.to);
      break;
    }
    case LoopEvent::Type::overrun:
      last_overrun_cycle_ = e.cycle;
      if (const auto r = overrun_log_.add(e.count, sys::monotonic_ns())) log_overrun(*r);
      break;
    case LoopEvent::Type::command_applied:
    case LoopEvent::Type::command_rejected: {
      const bool applied = e.type == LoopEvent::Type::command_applied;
      journal::Fields f;
      f.event = journal::kCommand;
      f.command = command_name(e.command);
      f.result = applied ? "applied" : "rejected";
      f.cycle = e.cycle;
      if (e.command == RtCommand::Type::acknowledge) {
        log_acknowledge(e, f);
        break;
      }
      std::optional<SourceLogLimiter::Suppressed> ended;
      const bool log = command_log_.admit(0, sys::monotonic_ns(), ended);
      if (ended) log_commands_suppressed(*ended);
      if (log) {
        journal::log_event(applied ? lvl::info : lvl::warn, f,
                           fmt::format("command {} {}", f.command, applied ? "applied" : "rejected by the loop"));
      }
      break;
    }
    case LoopEvent::Type::fault_isolated: {
      const EventEntry entry = fault_isolated_entry(e);
      journal::log_event(entry.level, entry.fields, entry.message);
      break;
    }
    case LoopEvent::Type::acknowledged: {
      const EventEntry entry = acknowledged_entry(e);
      journal::log_event(entry.level, entry.fields, entry.message);
      break;
    }
    case LoopEvent::Type::fault_detected:
    case LoopEvent::Type::fault_cleared: {
      const bool detected = e.type == LoopEvent::Type::fault_detected;
      journal::Fields f;
      f.event = journal::kFaultDetected;
      f.result = detected ? "detected" : "cleared";
      f.cycle = e.cycle;
      if (detected) {
        f.extra = {{"LOST_FLOW_M3_S", fmt::format("{:.6g}", e.value_a)},
                   {"ALPHA_APPARENT", fmt::format("{:.4f}", 1.0 - e.value_b)}};
        journal::log_event(lvl::warn, f,
                           fmt::format("fault detected (cycle {}): lost flow {:.3g} L/min, apparent alpha {:.3f}",
                                       e.cycle, e.value_a * 6.0e4, 1.0 - e.value_b));
      } else {
        journal::log_event(lvl::info, f, fmt::format("fault cleared (cycle {})", e.cycle));
      }
      break;
    }
    case LoopEvent::Type::experiment_started:
    case LoopEvent::Type::experiment_ended: {
      const EventEntry entry = experiment_entry(e);
      journal::log_event(entry.level, entry.fields, entry.message);
      break;
    }
    case LoopEvent::Type::telemetry_dropped: break;
    case LoopEvent::Type::babbling_started:
    case LoopEvent::Type::babbling_ended: log_babbling(e); break;
  }
}

// An acknowledge's outcome: logged, and the awaiting request answered with
// what was released (or why nothing was).
void EventLog::log_acknowledge(const LoopEvent& e, const journal::Fields& f) {
  const AcknowledgeOutcome o = latches_.take_outcome(e, loop_.state());
  const CommandResult answer = acknowledge_response(o);
  if (o.released) {
    journal::log_event(lvl::info, f,
                       fmt::format("command acknowledge applied: {} released",
                                   o.released_state ? control::to_string(*o.released_state) : "a latched state"));
  } else {
    journal::log_event(lvl::warn, f,
                       fmt::format("command acknowledge rejected by the loop: nothing was latched (state {})",
                                   control::to_string(o.state)));
  }
  if (on_acknowledge_) on_acknowledge_(answer);
}

void EventLog::log_babbling(const LoopEvent& e) {
  const bool started = e.type == LoopEvent::Type::babbling_started;
  journal::Fields f;
  f.event = journal::kBabbling;
  f.result = started ? "started" : "ended";
  f.cycle = e.cycle;
  f.extra = {{"EPISODE", std::to_string(e.count)}, {"SENSOR_FRAMES_HZ", fmt::format("{:.0f}", e.sensor_frames_hz)}};
  const config::SocketCanConfig& sc = config_.driver.socketcan;
  if (started) {
    journal::log_event(
        lvl::warn, f,
        fmt::format("bus: a node is babbling on the level sensor's ID 0x{:03X} ({}: {:.0f} frames/s there, the "
                    "sensor sends {} Hz; episode {}, cycle {}): pump flow 0 while it lasts",
                    sc.level_sensor_id,
                    e.babble_cause == drivers::BabbleCause::bound
                        ? fmt::format("the receive bound of {} frames was hit {} cycles in a row",
                                      driver_.bus_limits().max_rx_per_cycle, sc.babble_bound_cycles)
                        : fmt::format("more than {} times the sensor's rate", sc.babble_rate_factor),
                    e.sensor_frames_hz, config_.plant.sensor_rate_hz, e.count, e.cycle));
  } else {
    journal::log_event(lvl::info, f,
                       fmt::format("bus: the babbling on the level sensor's ID 0x{:03X} stopped (episode {}, "
                                   "cycle {}); the pump runs again after {} good samples",
                                   sc.level_sensor_id, e.count, e.cycle, config_.safety.recovery_samples));
  }
}

void EventLog::log_commands_suppressed(const SourceLogLimiter::Suppressed& s) {
  journal::Fields f;
  f.event = journal::kCommand;
  f.result = "suppressed";
  f.extra = {{"SUPPRESSED", std::to_string(s.count)}};
  journal::log_event(lvl::warn, f,
                     fmt::format("command log: {} applied/rejected entries of the loop not logged in the last {:.1f} s "
                                 "(more than {} per {} s)",
                                 s.count, static_cast<double>(s.window_ns) * 1e-9, command_log_.burst(),
                                 command_log_.window_ns() / 1'000'000'000));
}

void EventLog::log_overrun(const WindowedCount::Report& r) {
  journal::Fields f;
  f.event = journal::kOverrun;
  f.cycle = last_overrun_cycle_;
  f.state = control::to_string(loop_.state());
  f.skipped = r.count;
  if (r.first) {
    journal::log_event(lvl::warn, f,
                       fmt::format("RT loop overrun: {} cycle(s) skipped (total {})", r.count, loop_.overruns()));
  } else {
    journal::log_event(lvl::warn, f,
                       fmt::format("RT loop overrun: {} cycle(s) skipped in the last {} s (total {})", r.count,
                                   (r.since_ns + 500'000'000) / 1'000'000'000, loop_.overruns()));
  }
}

}  // namespace tank::daemon
