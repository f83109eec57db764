// Proves the RT cycle allocates nothing after warm-up: every allocation and
// free made on the RT thread is counted, and after warm-up there must be none.
//
// The counting is tests/support/alloc_counter: malloc wrappers in normal
// builds, the sanitizer runtime's allocation hooks under ASan/TSan.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <thread>

#include "tank/daemon/rt_loop.hpp"
#include "alloc_counter.hpp"
#include "tank/hil/sim_driver.hpp"
#include "tank/sys/clock.hpp"

namespace tank::daemon {
namespace {

using namespace std::chrono_literals;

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
  auto c = config::load_config(TANK_SOURCE_DIR "/config/tankd.json");
  c.loop.period_ms = 1.0;
  c.sim.x0_m = 0.39;
  c.sim.sensor_noise_m = 0.0005;
  SpscRing<TelemetrySample> telemetry(1 << 14);
  SpscRing<RtCommand> commands(64);
  SpscRing<LoopEvent> events(1 << 14);
  hil::SimDriver driver(hil::sim_driver_params_from(c));
  driver.configure();
  driver.activate(sys::monotonic_ns());
  RtLoop loop(c, driver, LoopChannels{telemetry, commands, events});
  loop.start([] { test::count_allocations_on_this_thread(true); });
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

}  // namespace
}  // namespace tank::daemon
