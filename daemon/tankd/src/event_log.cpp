#include "event_log.hpp"

#include <string>
#include <utility>

#include <spdlog/spdlog.h>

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
  }
  return "unknown";
}

}  // namespace

EventLog::EventLog(SpscRing<LoopEvent>& ring, const config::Config& config, const drivers::Driver& driver,
                   const RtLoop& loop, std::function<void(control::SafetyState)> on_state_changed)
    : ring_(ring), config_(config), driver_(driver), loop_(loop), on_state_changed_(std::move(on_state_changed)) {}

void EventLog::drain() {
  LoopEvent e;
  while (ring_.pop(e)) log(e);
}

void EventLog::poll(std::int64_t now_ns) {
  if (const auto held = overrun_log_.poll(now_ns)) log_overrun(*held);
}

void EventLog::flush(std::int64_t now_ns) {
  if (const auto held = overrun_log_.flush(now_ns)) log_overrun(*held);
}

void EventLog::log(const LoopEvent& e) {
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
      journal::log_event(applied ? lvl::info : lvl::warn, f,
                         fmt::format("command {} {}", f.command, applied ? "applied" : "rejected by the loop"));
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
    case LoopEvent::Type::telemetry_dropped: break;
    case LoopEvent::Type::babbling_started:
    case LoopEvent::Type::babbling_ended: log_babbling(e); break;
  }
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
