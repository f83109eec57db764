// tankd's fixed-period real-time loop. It owns time: absolute deadlines on
// CLOCK_MONOTONIC, overruns detected and caught up (missed cycles skipped and
// counted). Each cycle: apply up to kMaxCommandsPerCycle commands -> read the newest sample -> law ->
// safety -> write the pump command -> push one telemetry sample.
//
// The cycle allocates nothing, takes no lock, does no I/O besides the
// driver's non-blocking calls, never logs and never formats: what the I/O
// thread needs (telemetry, events) goes through SpscRings.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/diagnosis.hpp"
#include "tank/control/safety.hpp"
#include "tank/control/supervisor.hpp"
#include "tank/daemon/experiment_slot.hpp"
#include "tank/daemon/latency_histogram.hpp"
#include "tank/daemon/rt_setup.hpp"
#include "tank/daemon/rt_types.hpp"
#include "tank/daemon/spsc_ring.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/drivers/fault_injector.hpp"
#include "tank/experiment/outcome.hpp"
#include "tank/experiment/schedule_player.hpp"

namespace tank::daemon {

struct LoopChannels {
  SpscRing<TelemetrySample>& telemetry;  // RT -> I/O
  SpscRing<RtCommand>& commands;         // I/O -> RT
  SpscRing<LoopEvent>& events;           // RT -> I/O
};

class RtLoop {
 public:
  // Commands one cycle applies at most; the rest wait in the ring for the
  // next cycles. Each costs well under a microsecond and emits one event:
  // 16 x (5 ms I/O tick / 1 ms shortest period + 1 late cycle) = 96 events
  // between two drains of the 1024-event ring, and the 256-command ring
  // empties in 16 cycles. 16 per cycle is 1600 commands/s at 10 ms, beyond
  // what the control socket's clients send (a full ring answers "busy").
  static constexpr std::size_t kMaxCommandsPerCycle = 16;

  // Throws std::invalid_argument for parameters the controller rejects.
  RtLoop(const config::Config& config, drivers::Driver& driver, LoopChannels channels);
  ~RtLoop();
  RtLoop(const RtLoop&) = delete;
  RtLoop& operator=(const RtLoop&) = delete;

  // Starts the RT thread and waits until it has applied its RT settings.
  // `on_thread_start` runs first on the new thread (tests use it).
  void start(std::function<void()> on_thread_start = {});
  // Asks the loop to stop: it writes flow 0 in a last cycle and returns.
  void request_stop() noexcept { stop_.store(true, std::memory_order_release); }
  void join();
  bool running() const noexcept { return running_.load(std::memory_order_acquire); }

  const RtOutcome& rt_outcome() const noexcept { return rt_outcome_; }

  // Observable from any thread.
  std::uint64_t cycles() const noexcept { return cycles_.load(std::memory_order_acquire); }
  std::uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }
  std::uint64_t telemetry_dropped() const noexcept { return telemetry_dropped_.load(std::memory_order_relaxed); }
  control::SafetyState state() const noexcept { return state_.load(std::memory_order_relaxed); }
  const LatencyHistogram& latency() const noexcept { return latency_; }
  const LatencyHistogram& compute() const noexcept { return compute_; }
  std::int64_t period_ns() const noexcept { return period_ns_; }
  // The experiment's hand-over (experiment_slot.hpp): the I/O thread claims,
  // fills and publishes the plan; the loop starts it at its next cycle.
  ExperimentSlot& experiment_slot() noexcept { return experiment_slot_; }

  // One cycle without sleeping, for tests and benchmarks: `deadline_ns` is
  // when it should have run, `wake_ns` when it did. RT thread (or a test
  // thread while the loop is not started) only.
  void run_cycle(std::int64_t deadline_ns, std::int64_t wake_ns) noexcept;
  // The parameters the diagnosis runs with. The same threads only.
  const control::DiagnosisParams& diagnosis_params() const noexcept { return diagnoser_.params(); }
  // The last cycle: safety latched to stopped, flow 0 written.
  void run_final_cycle(std::int64_t now_ns) noexcept;

 private:
  void thread_main(std::function<void()> on_thread_start);
  void apply(const RtCommand& cmd, std::int64_t now_ns) noexcept;
  void emit(const LoopEvent& e) noexcept;
  // The experiment's part of a cycle: start a published plan, end one that is
  // over or aborted, play the schedule at the cycle's time.
  void play_experiment(std::int64_t now_ns) noexcept;
  void end_experiment(experiment::ExperimentEnd why, std::int64_t now_ns) noexcept;

  const std::int64_t period_ns_;
  const RtRequest rt_request_;
  const bool rt_wanted_;
  drivers::Driver& driver_;
  drivers::FaultInjector* const faults_;  // simulated plants only; else nullptr
  LoopChannels ch_;
  std::vector<control::Vec<1>> history_;
  control::TankController controller_;
  control::SafetyLayer safety_;
  const control::DiagnosisParams diagnosis_params_;
  std::vector<control::Vec<1>> diagnosis_flow_;
  std::vector<control::Vec<1>> diagnosis_twin_;
  control::Diagnoser diagnoser_;
  control::Supervisor supervisor_;
  drivers::LevelSample sample_{};
  drivers::PumpStatusSample pump_{};
  std::uint32_t last_pump_sequence_{0};
  bool pump_seen_{false};
  control::FaultClass fault_class_{control::FaultClass::none};  // the diagnosis's class in the previous cycle
  std::uint32_t last_sequence_{0};
  bool have_sample_{false};
  std::int64_t pending_stall_ns_{0};
  std::int64_t first_deadline_ns_{-1};  // the first cycle's deadline: the law's grid time 0
  bool fault_detected_{false};          // the detector's verdict in the previous cycle
  bool babbling_{false};  // the driver's babbling flag as of the last cycle (for its events)

  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  std::atomic<bool> setup_done_{false};
  RtOutcome rt_outcome_{};
  std::atomic<std::uint64_t> cycles_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> telemetry_dropped_{0};
  std::atomic<control::SafetyState> state_{control::SafetyState::startup};
  LatencyHistogram latency_;
  LatencyHistogram compute_;
  std::uint64_t events_dropped_{0};

  // The experiment (RT thread only, but the slot's hand-over).
  ExperimentSlot experiment_slot_;
  const ExperimentPlan* experiment_{nullptr};  // the plan being played, or nullptr
  std::optional<experiment::SchedulePlayer> player_;
  std::int64_t experiment_start_ns_{0};
  double experiment_t_s_{0.0};                 // this cycle's time since its start
  int experiment_setpoint_entry_{-1};
  std::uint64_t experiment_run_{0};            // the running or last experiment's number
  config::FaultMask experiment_emulated_{0};   // the emulated faults in effect this cycle
  std::mt19937_64 emulation_rng_;              // an emulated sensor_noise's generator (seeded per run)
  std::normal_distribution<double> emulation_unit_{0.0, 1.0};
  experiment::ExperimentEnd experiment_ended_{experiment::ExperimentEnd::none};
};

}  // namespace tank::daemon
