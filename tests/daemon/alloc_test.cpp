// Proves the RT cycle allocates nothing after warm-up: every allocation and
// free made on the RT thread is counted, and after warm-up there must be none.
//
// Normal builds wrap malloc and friends in this test binary.  Under ASan/TSan
// the sanitizer runtime owns malloc (memory from __libc_malloc would be unknown
// to its allocator), so the count comes from the sanitizer's own allocation
// hooks instead; they see operator new too, as the wrappers do through malloc.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <thread>

#include "tank/daemon/rt_loop.hpp"
#include "tank/drivers/sim_driver.hpp"

namespace {
thread_local bool t_counted_thread = false;
std::atomic<std::uint64_t> g_rt_allocations{0};
std::atomic<std::uint64_t> g_rt_frees{0};
}  // namespace

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
// From <sanitizer/allocator_interface.h> (not shipped with gcc 12's headers).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void count_malloc(const volatile void*, std::size_t) {
  if (t_counted_thread) g_rt_allocations.fetch_add(1, std::memory_order_relaxed);
}
void count_free(const volatile void* p) {
  if (t_counted_thread && p != nullptr) g_rt_frees.fetch_add(1, std::memory_order_relaxed);
}
// Installed before main (and before any test runs); the runtime keeps a few slots.
const bool g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(count_malloc, count_free) != 0;
}  // namespace
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
}

namespace {
const bool g_hooks_installed = true;
}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  if (t_counted_thread) g_rt_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) {
  if (t_counted_thread) g_rt_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) {
  if (t_counted_thread) g_rt_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void free(void* p) {
  if (t_counted_thread && p != nullptr) g_rt_frees.fetch_add(1, std::memory_order_relaxed);
  __libc_free(p);
}
}
#endif

namespace tank::daemon {
namespace {

using namespace std::chrono_literals;

TEST(RtLoopAllocations, CountingHookSeesAnAllocationOnTheCountedThread) {
  // The hook itself must work, or the zero below means nothing.
  ASSERT_TRUE(g_hooks_installed) << "the sanitizer runtime refused the allocation hooks";
  std::thread t([] {
    t_counted_thread = true;
    const auto before = g_rt_allocations.load();
    const auto frees_before = g_rt_frees.load();
    // volatile: gcc may otherwise elide a malloc/free pair whose memory is never used.
    void* volatile p = std::malloc(64);
    const auto after = g_rt_allocations.load();
    std::free(p);
    const auto frees_after = g_rt_frees.load();
    t_counted_thread = false;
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
  drivers::SimDriver driver(c);
  driver.configure();
  driver.activate(monotonic_ns());
  RtLoop loop(c, driver, LoopChannels{telemetry, commands, events});
  loop.start([] { t_counted_thread = true; });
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
  const auto allocs_before = g_rt_allocations.load();
  const auto frees_before = g_rt_frees.load();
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
  const auto allocs_after = g_rt_allocations.load();
  const auto frees_after = g_rt_frees.load();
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
