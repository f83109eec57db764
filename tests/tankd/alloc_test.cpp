// Proves the RT cycle allocates nothing after warm-up: every allocation and
// free made on the RT thread is counted, and after warm-up there must be none.
//
// The counting is tests/support/alloc_counter: malloc wrappers in normal
// builds, the sanitizer runtime's allocation hooks under ASan/TSan.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <initializer_list>
#include <optional>
#include <thread>

#include "fixed_level_driver.hpp"
#include "tank/daemon/rt_loop.hpp"
#include "alloc_counter.hpp"
#include "tank/hil/sim_driver.hpp"
#include "tank/sys/clock.hpp"

namespace tank::daemon {
namespace {

using namespace std::chrono_literals;

// The loop at 1 ms on the sim driver, started on its own thread with every
// allocation and free of that thread counted; each test drives it through
// its rings and its experiment slot.
struct CountedSimLoop {
  explicit CountedSimLoop(double sensor_noise_m)
      : config(config_with_noise(sensor_noise_m)), driver(hil::sim_driver_params_from(config)) {
    driver.configure();
    driver.activate(sys::monotonic_ns());
    loop.emplace(config, driver, LoopChannels{telemetry, commands, events});
    loop->start([] { test::count_allocations_on_this_thread(true); });
  }
  static config::Config config_with_noise(double sensor_noise_m) {
    auto c = config::load_config(TANK_SOURCE_DIR "/config/tankd.json");
    c.loop.period_ms = 1.0;
    c.sim.x0_m = 0.39;
    c.sim.sensor_noise_m = sensor_noise_m;
    return c;
  }
  config::Config config;
  SpscRing<TelemetrySample> telemetry{1 << 14};
  SpscRing<RtCommand> commands{64};
  SpscRing<LoopEvent> events{1 << 14};
  hil::SimDriver driver;
  std::optional<RtLoop> loop;
};

TEST(RtLoopAllocations, CountingHookSeesAnAllocationOnTheCountedThread) {
  // The hook itself must work, or the zero below means nothing.
  ASSERT_TRUE(test::allocation_hooks_installed()) << "the sanitizer runtime refused the allocation hooks";
  std::thread t([] {
    test::count_allocations_on_this_thread(true);
    const auto before = test::counted_allocations();
    const auto frees_before = test::counted_frees();
    // volatile: gcc may otherwise elide a malloc/free pair whose memory is never used.
    void* volatile p = std::malloc(64);
    const auto after = test::counted_allocations();
    std::free(p);
    const auto frees_after = test::counted_frees();
    test::count_allocations_on_this_thread(false);
    EXPECT_EQ(after, before + 1);
    EXPECT_EQ(frees_after, frees_before + 1);
  });
  t.join();
}

TEST(RtLoopAllocations, NoHeapAllocationPerCycleAfterWarmUp) {
  // GIVEN the loop at 1 ms with the sim driver, sensor faults and commands flowing
  CountedSimLoop h(0.0005);
  auto& telemetry = h.telemetry;
  auto& commands = h.commands;
  auto& events = h.events;
  RtLoop& loop = *h.loop;
  auto drain = [&] {
    TelemetrySample s;
    while (telemetry.pop(s)) {
    }
    LoopEvent e;
    while (events.pop(e)) {
    }
  };
  // warm-up: thread start, RT setup, first cycles
  for (int i = 0; i < 20; ++i) {
    std::this_thread::sleep_for(10ms);
    drain();
  }
  const auto cycles_before = loop.cycles();
  const auto allocs_before = test::counted_allocations();
  const auto frees_before = test::counted_frees();
  // WHEN it runs ~2000 cycles, with setpoint, mode and fault commands
  for (int i = 0; i < 200; ++i) {
    std::this_thread::sleep_for(10ms);
    drain();
    RtCommand cmd;
    switch (i % 4) {
      case 0: cmd.type = RtCommand::Type::set_setpoint; cmd.setpoint_m = 0.38 + 0.0001 * i; break;
      case 1: cmd.type = RtCommand::Type::set_mode; cmd.mode = (i % 8 == 1) ? control::ControlMode::nominal : control::ControlMode::ftc; break;
      case 2:
        cmd.type = RtCommand::Type::inject_fault;
        cmd.fault.type = (i % 12 == 2) ? config::FaultType::sensor_nan : config::FaultType::leak;
        cmd.fault.area_m2 = 1e-5;
        cmd.fault.end_s = 0.02;
        break;
      default: cmd.type = RtCommand::Type::clear_faults; break;
    }
    commands.push(cmd);
  }
  const auto cycles_after = loop.cycles();
  const auto allocs_after = test::counted_allocations();
  const auto frees_after = test::counted_frees();
  loop.request_stop();
  loop.join();
  // THEN not one allocation or free on the RT thread
  EXPECT_GT(cycles_after - cycles_before, 1000U);
  EXPECT_EQ(allocs_after - allocs_before, 0U) << "over " << (cycles_after - cycles_before) << " cycles";
  EXPECT_EQ(frees_after - frees_before, 0U);
  std::printf("[ allocations ] %llu cycles, %llu allocations, %llu frees on the RT thread after warm-up\n",
              static_cast<unsigned long long>(cycles_after - cycles_before),
              static_cast<unsigned long long>(allocs_after - allocs_before),
              static_cast<unsigned long long>(frees_after - frees_before));
}


// An experiment's plan with every list full: 64 setpoint entries (steps and
// ramps), 16 law switches, and `faults` (each a short window).
ExperimentPlan full_plan(const config::Config& c, double duration_s, std::initializer_list<config::FaultType> faults) {
  ExperimentPlan p;
  p.duration_s = duration_s;
  p.config_setpoint_m = c.control.setpoint_m;
  p.config_mode = c.control.mode;
  const double step_s = duration_s / static_cast<double>(config::kMaxSetpointSteps + 1);
  for (std::size_t i = 0; i < config::kMaxSetpointSteps; ++i) {
    p.schedule.setpoint[i] = {static_cast<double>(i) * step_s, 0.3 + 0.001 * static_cast<double>(i % 7),
                              i % 2 == 0 ? 0.0 : 0.5 * step_s};
  }
  p.schedule.setpoint_count = config::kMaxSetpointSteps;
  for (std::size_t i = 0; i < config::kMaxModeSwitches; ++i) {
    p.schedule.mode[i] = {static_cast<double>(i) * duration_s / static_cast<double>(config::kMaxModeSwitches + 1),
                          static_cast<control::ControlMode>(i % 3)};
  }
  p.schedule.mode_count = config::kMaxModeSwitches;
  for (const config::FaultType t : faults) {
    config::FaultSpec& f = p.faults[p.fault_count];
    f.type = t;
    f.start_s = 0.1 * static_cast<double>(p.fault_count) * duration_s;
    f.end_s = f.start_s + 0.3 * duration_s;
    f.alpha = 0.7;
    f.area_m2 = 5e-6;
    f.amplitude_m3_s = 1e-5;
    f.period_s = p.fault_count % 2 == 0 ? 0.0 : 0.05;
    f.offset_m = 0.0005;
    f.rate_m_s = 1e-4;
    ++p.fault_count;
  }
  return p;
}

// Claims, fills and publishes as the daemon's I/O thread does; false while one runs.
bool hand_over(ExperimentSlot& slot, const ExperimentPlan& plan) {
  ExperimentPlan* p = slot.claim();
  if (p == nullptr) return false;
  const std::uint64_t run = p->run;
  *p = plan;
  p->run = run;
  slot.publish();
  return true;
}

TEST(RtLoopAllocations, NoHeapAllocationWhileExperimentsPlayOnTheSimDriver) {
  // GIVEN the loop at 1 ms with the sim driver, its plant playing the experiments' faults
  CountedSimLoop h(0.0);
  const config::Config& c = h.config;
  auto& telemetry = h.telemetry;
  auto& events = h.events;
  RtLoop& loop = *h.loop;
  std::uint64_t started = 0;
  std::uint64_t ended = 0;
  auto drain = [&] {
    TelemetrySample s;
    while (telemetry.pop(s)) {
    }
    LoopEvent e;
    while (events.pop(e)) {
      started += e.type == LoopEvent::Type::experiment_started ? 1U : 0U;
      ended += e.type == LoopEvent::Type::experiment_ended ? 1U : 0U;
    }
  };
  for (int i = 0; i < 20; ++i) {
    std::this_thread::sleep_for(10ms);
    drain();
  }
  const ExperimentPlan plan = full_plan(c, 0.06, {config::FaultType::loss_of_effectiveness, config::FaultType::leak,
                                                  config::FaultType::sensor_bias});
  const auto cycles_before = loop.cycles();
  const auto allocs_before = test::counted_allocations();
  const auto frees_before = test::counted_frees();
  // WHEN experiments start, play, complete or are aborted, ~2000 cycles
  for (int i = 0; i < 200; ++i) {
    std::this_thread::sleep_for(10ms);
    drain();
    if (i % 10 == 5) (void)loop.experiment_slot().request_abort();
    (void)hand_over(loop.experiment_slot(), plan);
  }
  const auto cycles_after = loop.cycles();
  const auto allocs_after = test::counted_allocations();
  const auto frees_after = test::counted_frees();
  loop.request_stop();
  loop.join();
  drain();
  // THEN experiments ran, and not one allocation or free on the RT thread
  EXPECT_GT(cycles_after - cycles_before, 1000U);
  EXPECT_GT(started, 20U);
  EXPECT_GT(ended, 20U);
  EXPECT_EQ(allocs_after - allocs_before, 0U) << "over " << (cycles_after - cycles_before) << " cycles";
  EXPECT_EQ(frees_after - frees_before, 0U);
  std::printf("[ allocations ] %llu cycles, %llu experiments, %llu allocations, %llu frees on the RT thread\n",
              static_cast<unsigned long long>(cycles_after - cycles_before), static_cast<unsigned long long>(started),
              static_cast<unsigned long long>(allocs_after - allocs_before),
              static_cast<unsigned long long>(frees_after - frees_before));
}

// A rig without a simulated plant (the emulation path): a fixed level.
using RigDriver = test::FixedLevelDriver;

TEST(RtLoopAllocations, NoHeapAllocationWhileAnExperimentsFaultsAreEmulated) {
  // GIVEN the loop on a driver without a simulated plant, cycles run on a counted thread
  auto c = config::load_config(TANK_SOURCE_DIR "/config/tankd.json");
  SpscRing<TelemetrySample> telemetry(1 << 14);
  SpscRing<RtCommand> commands(64);
  SpscRing<LoopEvent> events(1 << 14);
  RigDriver driver;
  RtLoop loop(c, driver, LoopChannels{telemetry, commands, events});
  ExperimentPlan plan = full_plan(c, 2.0, {config::FaultType::loss_of_effectiveness, config::FaultType::additive,
                                           config::FaultType::additive, config::FaultType::sensor_bias,
                                           config::FaultType::sensor_drift});
  plan.emulate = true;
  std::int64_t now = 1'000'000'000;
  std::uint64_t allocs = 0;
  std::uint64_t frees = 0;
  std::uint64_t emulated_cycles = 0;
  std::thread t([&] {
    auto cycle = [&] {
      now += loop.period_ns();
      loop.run_cycle(now, now);
      TelemetrySample s;
      while (telemetry.pop(s)) emulated_cycles += s.experiment_emulated != 0 ? 1U : 0U;
      LoopEvent e;
      while (events.pop(e)) {
      }
    };
    for (int i = 0; i < 50; ++i) cycle();  // warm-up
    emulated_cycles = 0;
    test::count_allocations_on_this_thread(true);
    const auto a0 = test::counted_allocations();
    const auto f0 = test::counted_frees();
    // WHEN three experiments play their schedules and emulate their faults (200 cycles each, 2 s at 10 ms)
    for (int run = 0; run < 3; ++run) {
      (void)hand_over(loop.experiment_slot(), plan);
      for (int i = 0; i < 205; ++i) cycle();
    }
    allocs = test::counted_allocations() - a0;
    frees = test::counted_frees() - f0;
    test::count_allocations_on_this_thread(false);
  });
  t.join();
  // THEN the faults were emulated, and nothing was allocated or freed
  EXPECT_GT(emulated_cycles, 300U);
  EXPECT_EQ(allocs, 0U);
  EXPECT_EQ(frees, 0U);
}

}  // namespace
}  // namespace tank::daemon
