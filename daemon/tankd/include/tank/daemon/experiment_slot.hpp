// An experiment as tankd's RT loop plays it (tankctl experiment run): the
// schedule and faults the I/O thread parsed against the running
// configuration, in a fixed-capacity plan that the loop owns and the I/O
// thread fills. No allocation and no lock cross between the threads: the plan
// changes hands through one atomic state (ExperimentSlot), and the RT thread
// never frees anything.
//
//   free --claim (I/O)--> claimed --publish (I/O)--> pending --take (RT)--> running --end (RT)--> free
//                           \--release (I/O: not started)--> free
//
// Only its holder touches the plan: the I/O thread while claimed, the RT
// thread while pending or running (it reads the plan, never writes it).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "tank/config/experiment.hpp"
#include "tank/config/faults.hpp"
#include "tank/control/control_mode.hpp"

namespace tank::daemon {

struct ExperimentPlan {
  config::Experiment schedule{};
  std::array<config::FaultSpec, config::kMaxFaults> faults{};
  std::size_t fault_count{0};
  // How the faults are played: false, injected as plant faults through the
  // driver's FaultInjector at the start (the sim driver); true, emulated by
  // the loop (experiment.allow_fault_emulation, tank/experiment/fault_emulation.hpp).
  bool emulate{false};
  double duration_s{0.0};
  // What the end restores: the running configuration's control.setpoint_m
  // and control.mode at the start.
  double config_setpoint_m{0.0};
  control::ControlMode config_mode{control::ControlMode::nominal};
  std::uint64_t run{0};  // experiments started since tankd started, this one included (telemetry experiment.run)
};

class ExperimentSlot {
 public:
  enum class State : std::uint8_t { free, claimed, pending, running };

  // I/O thread: the plan to fill, or nullptr while one is claimed, pending or running.
  ExperimentPlan* claim() noexcept {
    State expected = State::free;
    if (!state_.compare_exchange_strong(expected, State::claimed, std::memory_order_acquire)) return nullptr;
    plan_ = ExperimentPlan{};
    plan_.run = ++runs_;
    return &plan_;
  }
  // I/O thread: hands the filled plan to the RT loop (its next cycle starts it).
  void publish() noexcept {
    abort_.store(false, std::memory_order_relaxed);
    state_.store(State::pending, std::memory_order_release);
  }
  // I/O thread: gives back a claimed plan that is not to be started.
  void release() noexcept {
    --runs_;
    state_.store(State::free, std::memory_order_release);
  }
  // I/O thread: asks the loop to end the experiment; false when none is pending or running.
  bool request_abort() noexcept {
    const State s = state_.load(std::memory_order_acquire);
    if (s != State::pending && s != State::running) return false;
    abort_.store(true, std::memory_order_release);
    return true;
  }
  State state() const noexcept { return state_.load(std::memory_order_acquire); }
  // The plan's run number, for the I/O thread while it holds or has published the plan.
  std::uint64_t run() const noexcept { return plan_.run; }

  // RT thread: the published plan, now owned by the loop, or nullptr.
  const ExperimentPlan* take() noexcept {
    if (state_.load(std::memory_order_acquire) != State::pending) return nullptr;
    state_.store(State::running, std::memory_order_relaxed);
    return &plan_;
  }
  bool abort_requested() const noexcept { return abort_.load(std::memory_order_acquire); }
  // RT thread: the experiment ended; the plan is not read again.
  void end() noexcept {
    abort_.store(false, std::memory_order_relaxed);
    state_.store(State::free, std::memory_order_release);
  }

 private:
  ExperimentPlan plan_{};
  std::atomic<State> state_{State::free};
  std::atomic<bool> abort_{false};
  std::uint64_t runs_{0};  // the I/O thread's: plans published so far
};

}  // namespace tank::daemon
