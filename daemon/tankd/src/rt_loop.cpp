#include "tank/daemon/rt_loop.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <limits>

#include "tank/config/supervision.hpp"
#include "tank/sys/clock.hpp"

namespace tank::daemon {

using sys::monotonic_ns;
using sys::realtime_ns;

RtLoop::RtLoop(const config::Config& config, drivers::Driver& driver, LoopChannels channels)
    : period_ns_(static_cast<std::int64_t>(std::llround(config.loop.period_ms * 1e6))),
      rt_request_{config.loop.rt_priority, config.loop.cpu, config.loop.lock_memory},
      rt_wanted_(true),
      driver_(driver),
      faults_(driver.fault_injector()),
      ch_(channels),
      // The law's delay line steps once per cycle: x(t - d) is d / period cycles back.
      history_(control::TankController::storage_capacity(config.control, config.model.delay_s,
                                                         config.loop.period_ms * 1e-3)),
      // A stall's catch-up takes the pump as stopped after its own timeout.
      controller_(control::TankModel(config.model.tank), config.control, history_, config.model.delay_s,
                  config.loop.period_ms * 1e-3, config.plant.pump_timeout_ms * 1e-3),
      safety_(config::safety_params_from(config)),
      diagnosis_params_(config::diagnosis_params_from(config, config.loop.period_ms * 1e-3, driver.pump_status_mode())),
      diagnosis_flow_(control::Diagnoser::flow_storage(diagnosis_params_)),
      diagnosis_twin_(control::Diagnoser::twin_storage(diagnosis_params_)),
      diagnoser_(control::TankModel(config.model.tank), diagnosis_params_, diagnosis_flow_, diagnosis_twin_),
      supervisor_(controller_, diagnoser_, safety_, diagnosis_params_.rig.pump_status,
                  std::llround(config.plant.pump_timeout_ms * 1e6)) {}

RtLoop::~RtLoop() {
  request_stop();
  if (thread_.joinable()) thread_.join();
}

void RtLoop::start(std::function<void()> on_thread_start) {
  stop_.store(false, std::memory_order_release);
  thread_ = std::thread([this, hook = std::move(on_thread_start)]() mutable { thread_main(std::move(hook)); });
  while (!setup_done_.load(std::memory_order_acquire)) std::this_thread::yield();
}

void RtLoop::join() {
  if (thread_.joinable()) thread_.join();
}

void RtLoop::emit(const LoopEvent& e) noexcept {
  if (!ch_.events.push(e)) ++events_dropped_;
}

void RtLoop::apply(const RtCommand& cmd, std::int64_t now_ns) noexcept {
  LoopEvent ev;
  ev.type = LoopEvent::Type::command_applied;
  ev.command = cmd.type;
  ev.cycle = cycles_.load(std::memory_order_relaxed);
  switch (cmd.type) {
    case RtCommand::Type::set_setpoint: controller_.set_setpoint(cmd.setpoint_m); break;
    case RtCommand::Type::set_mode: controller_.set_mode(cmd.mode); break;
    case RtCommand::Type::set_params: {
      // The I/O thread answered the reload after TankController::accepts_change
      // on these very values (reload.cpp), which is what try_set_params
      // checks: a rejection here is a bug, logged as "rejected by the loop".
      control::DiagnosisParams diagnosis = cmd.diagnosis;
      diagnosis.rig.pump_status = diagnoser_.params().rig.pump_status;
      if (control::Diagnoser::reloadable_change_only(diagnoser_.params(), diagnosis) &&
          controller_.try_set_params(cmd.law)) {
        safety_.set_params(cmd.safety);
        (void)diagnoser_.retune(diagnosis);  // valid: the reload's rules judged this very design
      } else {
        ev.type = LoopEvent::Type::command_rejected;
      }
      break;
    }
    case RtCommand::Type::inject_fault:
      if (faults_ == nullptr || !faults_->inject_fault(now_ns, cmd.fault)) ev.type = LoopEvent::Type::command_rejected;
      break;
    case RtCommand::Type::clear_faults:
      if (faults_ != nullptr) {
        faults_->clear_faults();
      } else {
        ev.type = LoopEvent::Type::command_rejected;
      }
      break;
    case RtCommand::Type::stall_loop: pending_stall_ns_ = cmd.stall_ns; break;
    case RtCommand::Type::acknowledge: {
      const control::SafetyState released = safety_.latched();
      const control::FaultClass held = diagnoser_.output().fault_class;
      if (supervisor_.acknowledge()) {
        LoopEvent ack;
        ack.type = LoopEvent::Type::acknowledged;
        ack.cycle = ev.cycle;
        ack.from = released;
        ack.fault_class = held;
        emit(ack);
      } else {
        ev.type = LoopEvent::Type::command_rejected;
      }
      break;
    }
  }
  emit(ev);
}

void RtLoop::run_cycle(std::int64_t deadline_ns, std::int64_t wake_ns) noexcept {
  if (first_deadline_ns_ < 0) first_deadline_ns_ = deadline_ns;  // the law's grid time 0
  RtCommand cmd;
  for (std::size_t n = 0; n < kMaxCommandsPerCycle && ch_.commands.pop(cmd); ++n) apply(cmd, wake_ns);

  const drivers::DriverStatus read_status = driver_.read(wake_ns, sample_);
  const bool new_sample = read_status == drivers::DriverStatus::ok && (!have_sample_ || sample_.sequence != last_sequence_);
  if (new_sample) {
    have_sample_ = true;
    last_sequence_ = sample_.sequence;
  }

  const drivers::DriverStatus pump_status = driver_.read_pump_status(wake_ns, pump_);
  if (pump_status == drivers::DriverStatus::ok && (!pump_seen_ || pump_.sequence != last_pump_sequence_)) {
    pump_seen_ = true;
    last_pump_sequence_ = pump_.sequence;
  }

  // Grid cycles since the law's last step: this one plus those an overrun
  // skipped (counted in overruns_), so that the law's histories stay in time.
  const std::uint64_t grid_now =
      cycles_.load(std::memory_order_relaxed) + overruns_.load(std::memory_order_relaxed) + 1U;
  const std::uint64_t elapsed = grid_now > controller_.grid_cycles() ? grid_now - controller_.grid_cycles() : 1U;
  constexpr std::uint64_t kMaxElapsed = std::numeric_limits<std::uint32_t>::max();
  // Read once, after read(): the babbling flag it carries is this cycle's.
  const drivers::BusCounters bus = driver_.bus_counters();

  control::SupervisorInput in;
  in.now_ns = wake_ns;
  in.elapsed_cycles = static_cast<std::uint32_t>(std::min(elapsed, kMaxElapsed));
  in.have_sample = have_sample_;
  in.new_sample = new_sample;
  in.level_m = sample_.level_m;
  in.sample_stamp_ns = sample_.stamp_ns;
  in.sample_valid = sample_.valid;
  in.pump_status_seen = pump_seen_;
  in.pump_flow_m3_s = pump_.delivered_flow_m3_s;
  in.pump_stamp_ns = pump_.stamp_ns;
  in.pump_fault_bits = pump_.fault_bits;
  in.pump_reports_timeout = pump_.reports_command_timeout;
  in.pump_command_timeout_ms = pump_.command_timeout_ms;
  in.driver_available = read_status != drivers::DriverStatus::unavailable;
  in.bus_babbling = bus.babbling;
  in.foreign_commander = bus.foreign_commander;
  const control::SafetyState before = safety_.state();
  const control::SupervisorOutput sup = supervisor_.step(in);
  const control::ControlOutput& out = sup.law;
  const control::SafetyDecision& decision = sup.decision;
  const control::DiagnosisOutput& diag = sup.diagnosis;

  drivers::PumpCommand pump;
  pump.flow_m3_s = decision.flow_m3_s;
  pump.enable = !decision.safe;
  pump.safe_state = decision.safe;
  pump.mode = controller_.params().mode;
  const drivers::DriverStatus write_status = driver_.write(wake_ns, pump);
  // The estimators must see what reached the pump, not what the law asked
  // for: after the safety layer, and, when the command could not be sent,
  // the last one that was until the pump's timeout, 0 after it.
  supervisor_.sent(decision.flow_m3_s, write_status == drivers::DriverStatus::ok);

  if (diag.fault_class != fault_class_) {
    fault_class_ = diag.fault_class;
    if (diag.fault_class != control::FaultClass::none) {
      LoopEvent ev;
      ev.type = LoopEvent::Type::fault_isolated;
      ev.cycle = cycles_.load(std::memory_order_relaxed);
      ev.fault_class = diag.fault_class;
      ev.sensor_verdict = diag.sensor;
      switch (diag.fault_class) {
        case control::FaultClass::pump: ev.value_a = diag.alpha; break;
        case control::FaultClass::leak:
        case control::FaultClass::pump_or_leak: ev.value_a = diag.leak_flow_m3_s; break;
        case control::FaultClass::sensor: ev.value_a = diag.sensor_offset_m; break;
        case control::FaultClass::none:
        case control::FaultClass::unknown: ev.value_a = std::numeric_limits<double>::quiet_NaN(); break;
      }
      ev.value_b = diag.isolated_s - diag.onset_s;
      emit(ev);
    }
  }

  if (out.fault_detected != fault_detected_) {
    fault_detected_ = out.fault_detected;
    LoopEvent ev;
    ev.type = out.fault_detected ? LoopEvent::Type::fault_detected : LoopEvent::Type::fault_cleared;
    ev.cycle = cycles_.load(std::memory_order_relaxed);
    ev.value_a = out.fault_flow_m3_s;
    ev.value_b = out.fault_loe;
    emit(ev);
  }

  if (bus.babbling != babbling_) {
    babbling_ = bus.babbling;
    LoopEvent ev;
    ev.type = bus.babbling ? LoopEvent::Type::babbling_started : LoopEvent::Type::babbling_ended;
    ev.cycle = cycles_.load(std::memory_order_relaxed);
    ev.count = bus.babble_events;
    ev.babble_cause = static_cast<drivers::BabbleCause>(bus.babble_cause);
    ev.sensor_frames_hz = bus.sensor_frames_hz;
    emit(ev);
  }

  if (decision.changed) {
    LoopEvent ev;
    ev.type = LoopEvent::Type::state_changed;
    ev.cycle = cycles_.load(std::memory_order_relaxed);
    ev.from = before;
    ev.to = decision.state;
    emit(ev);
    state_.store(decision.state, std::memory_order_relaxed);
  }

  TelemetrySample t;
  t.cycle = cycles_.load(std::memory_order_relaxed);
  t.t_ns = wake_ns;
  t.wall_ns = realtime_ns();
  t.state = decision.state;
  t.mode = controller_.params().mode;
  t.law_status = out.status;
  t.rt = rt_outcome_.fifo;
  t.level_m = have_sample_ ? sample_.level_m : std::numeric_limits<double>::quiet_NaN();
  t.level_delayed_m = out.xd_m;
  t.setpoint_m = out.xref_m;
  t.u_nom_m3_s = out.u_nom;
  t.u_add_m3_s = out.u_add;
  t.u_m3_s = out.u;
  t.flow_m3_s = decision.flow_m3_s;
  t.v_m2 = out.v;
  t.vdot_m2_s = out.vdot;
  t.u_active_m3_s = out.u_active;
  t.prediction_m = out.prediction_m;
  t.delta_hat_m_s = out.fault_rate_m_s;
  t.innovation_m = out.innovation_m;
  t.fault_detected = out.fault_detected;
  // The onset is in the law's grid time (cycles since its first step): on the
  // monotonic clock, it is that many periods after the first cycle's deadline.
  t.fault_since_ns = out.fault_detected ? first_deadline_ns_ + static_cast<std::int64_t>(
                                                                   std::llround(out.fault_onset_s * 1e9))
                                        : 0;
  t.fault_lost_flow_m3_s = out.fault_flow_m3_s;
  t.fault_alpha_apparent = 1.0 - out.fault_loe;
  t.sensor_age_ms = have_sample_ ? static_cast<double>(wake_ns - sample_.stamp_ns) * 1e-6
                                 : std::numeric_limits<double>::quiet_NaN();
  t.plant_faults = faults_ != nullptr ? faults_->active_faults() : drivers::FaultMask{0};
  t.pump_status_seen = pump_seen_;
  if (pump_seen_) {
    t.pump_flow_m3_s = pump_.delivered_flow_m3_s;
    t.pump_age_ms = static_cast<double>(wake_ns - pump_.stamp_ns) * 1e-6;
    t.pump_fault_bits = pump_.fault_bits;
  }
  t.diagnosis = diag;
  // The diagnosis stamps with the cycle's CLOCK_MONOTONIC in seconds (Supervisor).
  t.diagnosis_onset_ns = std::isfinite(diag.onset_s) ? std::llround(diag.onset_s * 1e9) : 0;
  t.diagnosis_isolated_ns = std::isfinite(diag.isolated_s) ? std::llround(diag.isolated_s * 1e9) : 0;
  t.read_status = read_status;
  t.write_status = write_status;
  t.latency_ns = wake_ns - deadline_ns;
  t.overruns = overruns_.load(std::memory_order_relaxed);
  t.driver = driver_.counters();
  t.bus = bus;

  latency_.record(wake_ns - deadline_ns);
  const std::int64_t compute_ns = monotonic_ns() - wake_ns;
  compute_.record(compute_ns);
  t.compute_ns = compute_ns;
  if (!ch_.telemetry.push(t)) telemetry_dropped_.fetch_add(1, std::memory_order_relaxed);
  cycles_.store(t.cycle + 1, std::memory_order_release);

  if (pending_stall_ns_ > 0) {
    // Test hook (loop.test_hooks): the loop stops making progress, as if stuck.
    sys::sleep_for_ns(pending_stall_ns_);
    pending_stall_ns_ = 0;
  }
}

void RtLoop::run_final_cycle(std::int64_t now_ns) noexcept {
  safety_.stop();
  run_cycle(now_ns, now_ns);
  driver_.deactivate(now_ns);
}

void RtLoop::thread_main(std::function<void()> on_thread_start) {
  if (on_thread_start) on_thread_start();
  rt_outcome_ = rt_wanted_ ? apply_rt_settings(rt_request_) : RtOutcome{};
  running_.store(true, std::memory_order_release);
  setup_done_.store(true, std::memory_order_release);

  std::int64_t deadline = monotonic_ns() + period_ns_;
  while (!stop_.load(std::memory_order_acquire)) {
    while (!sys::sleep_until_ns(deadline)) {
      // EINTR: a signal reached this thread; the deadline stands.
    }
    const std::int64_t wake = monotonic_ns();
    run_cycle(deadline, wake);
    deadline += period_ns_;
    // Overrun: the next deadline is already past. Skip the missed cycles
    // (count them) instead of running a burst of late cycles back to back.
    const std::int64_t now = monotonic_ns();
    if (now > deadline) {
      const std::int64_t missed = (now - deadline) / period_ns_ + 1;
      deadline += missed * period_ns_;
      overruns_.fetch_add(static_cast<std::uint64_t>(missed), std::memory_order_relaxed);
      LoopEvent ev;
      ev.type = LoopEvent::Type::overrun;
      ev.cycle = cycles_.load(std::memory_order_relaxed);
      ev.count = static_cast<std::uint64_t>(missed);
      emit(ev);
    }
  }
  run_final_cycle(monotonic_ns());
  running_.store(false, std::memory_order_release);
}

}  // namespace tank::daemon
