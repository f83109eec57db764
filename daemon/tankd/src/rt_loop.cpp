#include "tank/daemon/rt_loop.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>

#include "tank/config/supervision.hpp"
#include "tank/experiment/fault_emulation.hpp"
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

void RtLoop::end_experiment(experiment::ExperimentEnd why, std::int64_t now_ns) noexcept {
  // Back to the configuration's setpoint and law, emulations and injected
  // faults cleared (an injected fault without end_s would outlive the run).
  controller_.set_setpoint(experiment_->config_setpoint_m);
  if (controller_.params().mode != experiment_->config_mode) controller_.set_mode(experiment_->config_mode);
  if (!experiment_->emulate && experiment_->fault_count > 0 && faults_ != nullptr) faults_->clear_faults();
  LoopEvent ev;
  ev.type = LoopEvent::Type::experiment_ended;
  ev.cycle = cycles_.load(std::memory_order_relaxed);
  ev.count = experiment_->run;
  ev.experiment_end = why;
  ev.value_a = static_cast<double>(now_ns - experiment_start_ns_) * 1e-9;
  ev.to = safety_.state();
  experiment_ = nullptr;
  player_.reset();
  experiment_emulated_ = 0;
  experiment_setpoint_entry_ = -1;
  experiment_ended_ = why;
  experiment_slot_.end();  // the plan is not read after this
  emit(ev);
}

void RtLoop::play_experiment(std::int64_t now_ns) noexcept {
  if (experiment_ == nullptr) {
    const ExperimentPlan* plan = experiment_slot_.take();
    if (plan == nullptr) return;
    experiment_ = plan;
    experiment_start_ns_ = now_ns;
    experiment_run_ = plan->run;
    // An emulated sensor_noise's draws: one sequence per run number, so that a
    // run's noise can be told apart from another's and repeated.
    emulation_rng_.seed(plan->run);
    emulation_unit_.reset();
    player_.emplace(plan->schedule, plan->config_setpoint_m, plan->config_mode);
    LoopEvent ev;
    ev.type = LoopEvent::Type::experiment_started;
    ev.cycle = cycles_.load(std::memory_order_relaxed);
    ev.count = plan->run;
    ev.value_a = plan->duration_s;
    ev.value_b = plan->emulate ? 1.0 : 0.0;
    emit(ev);
    if (!plan->emulate && faults_ != nullptr) {
      // The simulated plant plays them, their start_s and end_s from now.
      for (std::size_t i = 0; i < plan->fault_count; ++i) {
        if (!faults_->inject_fault(now_ns, plan->faults[i])) {
          end_experiment(experiment::ExperimentEnd::fault_rejected, now_ns);
          return;
        }
      }
    }
  }
  const double t_s = static_cast<double>(now_ns - experiment_start_ns_) * 1e-9;
  experiment_t_s_ = t_s;
  if (experiment_slot_.abort_requested()) {
    end_experiment(experiment::ExperimentEnd::aborted_operator, now_ns);
    return;
  }
  if (t_s >= experiment_->duration_s) {
    end_experiment(experiment::ExperimentEnd::completed, now_ns);
    return;
  }
  // As set_setpoint and set_mode do; set_mode only on a switch, so that the
  // law's bumpless blend (control.mode_blend_s) runs once per switch.
  const experiment::SchedulePlayer::Now now = player_->at(t_s);
  experiment_setpoint_entry_ = now.setpoint_entry;
  controller_.set_setpoint(now.setpoint_m);
  if (controller_.params().mode != now.mode) controller_.set_mode(now.mode);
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

  // After the reads: a simulated plant's injected faults count from its time now.
  play_experiment(wake_ns);

  // Grid cycles since the law's last step: this one plus those an overrun
  // skipped (counted in overruns_), so that the law's histories stay in time.
  const std::uint64_t grid_now =
      cycles_.load(std::memory_order_relaxed) + overruns_.load(std::memory_order_relaxed) + 1U;
  const std::uint64_t elapsed = grid_now > controller_.grid_cycles() ? grid_now - controller_.grid_cycles() : 1U;
  constexpr std::uint64_t kMaxElapsed = std::numeric_limits<std::uint32_t>::max();
  // Read once, after read(): the babbling flag it carries is this cycle's.
  const drivers::BusCounters bus = driver_.bus_counters();

  // Emulated faults (experiment.allow_fault_emulation on a driver without a
  // FaultInjector): the sensor's part is added to the reading here, before
  // the law, the diagnosis and the safety layer; the pump's part to the
  // command the driver is sent, below.
  const bool emulating = experiment_ != nullptr && experiment_->emulate;
  const std::span<const config::FaultSpec> emulated =
      emulating ? std::span<const config::FaultSpec>(experiment_->faults.data(), experiment_->fault_count)
                : std::span<const config::FaultSpec>{};
  config::FaultMask emulated_now = 0;
  double level_offset_m = 0.0;
  if (emulating) {
    level_offset_m = experiment::emulated_level_offset_m(emulated, experiment_t_s_, emulated_now);
    const double noise_sd_m = experiment::emulated_noise_sd_m(emulated, experiment_t_s_, emulated_now);
    if (noise_sd_m > 0.0) level_offset_m += noise_sd_m * emulation_unit_(emulation_rng_);
  }
  const double level_m = sample_.level_m + level_offset_m;

  control::SupervisorInput in;
  in.now_ns = wake_ns;
  in.elapsed_cycles = static_cast<std::uint32_t>(std::min(elapsed, kMaxElapsed));
  in.have_sample = have_sample_;
  in.new_sample = new_sample;
  in.level_m = level_m;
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

  // An emulated sensor offset hides the true level from the safety layer: the
  // high-high protection is judged on the true reading too. At or above it,
  // flow 0 now and the experiment ends (next cycle the true reading reaches
  // the safety layer, which takes its own high_high).
  const bool true_level_high = level_offset_m != 0.0 && have_sample_ && sample_.valid &&
                               !(sample_.level_m < safety_.params().level_high_high_m);
  const bool safe = decision.safe || true_level_high;

  drivers::PumpCommand pump;
  pump.flow_m3_s = safe ? 0.0 : decision.flow_m3_s;
  if (emulating) {
    // Never into the safe state: flow 0 stays exactly 0; else clamped to [0, q_max].
    pump.flow_m3_s = experiment::emulated_pump_flow(emulated, experiment_t_s_, decision.flow_m3_s, safe,
                                                    safety_.params().pump_max_m3_s, emulated_now);
  }
  pump.enable = !safe;
  pump.safe_state = safe;
  pump.mode = controller_.params().mode;
  const drivers::DriverStatus write_status = driver_.write(wake_ns, pump);
  // The estimators must see what reached the pump, not what the law asked
  // for: after the safety layer, and, when the command could not be sent,
  // the last one that was until the pump's timeout, 0 after it. An emulated
  // pump fault (the command scaled or offset on its way to the driver) is
  // not what reached the pump from the controller's view: it is part of the
  // plant, as a worn pump would be on the rig, so the estimators and the
  // diagnosis get the unscaled command, as on the simulated plant, and find
  // the fault in the plant's response, which is what the experiment tests.
  supervisor_.sent(safe ? 0.0 : decision.flow_m3_s, write_status == drivers::DriverStatus::ok);
  experiment_emulated_ = emulated_now;
  if (experiment_ != nullptr && (control::is_fault(decision.state) || true_level_high)) {
    end_experiment(experiment::ExperimentEnd::aborted_safety, wake_ns);
  }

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
  t.level_m = have_sample_ ? level_m : std::numeric_limits<double>::quiet_NaN();
  t.level_delayed_m = out.xd_m;
  t.setpoint_m = out.xref_m;
  t.u_nom_m3_s = out.u_nom;
  t.u_add_m3_s = out.u_add;
  t.u_m3_s = out.u;
  t.flow_m3_s = safe ? 0.0 : decision.flow_m3_s;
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
  t.experiment_active = experiment_ != nullptr;
  t.experiment_run = experiment_run_;
  t.experiment_t_s = experiment_ != nullptr ? experiment_t_s_ : std::numeric_limits<double>::quiet_NaN();
  t.experiment_setpoint_entry = static_cast<std::int32_t>(experiment_setpoint_entry_);
  t.experiment_emulated = experiment_emulated_;
  t.experiment_sent_flow_m3_s = pump.flow_m3_s;
  t.experiment_true_level_m = have_sample_ ? sample_.level_m : std::numeric_limits<double>::quiet_NaN();
  t.experiment_ended = experiment_ended_;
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
  // tankd stops: an experiment still playing ends with it, as an operator's abort.
  if (experiment_ != nullptr) end_experiment(experiment::ExperimentEnd::aborted_operator, now_ns);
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
