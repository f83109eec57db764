// TankController::step allocates nothing, in every mode and on every path
// (dropped samples, skipped cycles, applied-flow overrides, mode changes,
// parameter updates on the RT path), counted by tests/support's allocation
// counter (malloc wrapped in normal builds, the sanitizer's hooks under
// ASan/TSan).
#include <gtest/gtest.h>

#include <cstdlib>
#include <limits>
#include <vector>

#include "alloc_counter.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/diagnosis.hpp"

namespace tank::control {
namespace {

TEST(ControllerAllocations, CountingHookSeesAnAllocation) {
  ASSERT_TRUE(test::allocation_hooks_installed());
  std::uint64_t allocations = 0;
  void* volatile p = nullptr;
  {
    const test::AllocationScope counting;
    p = std::malloc(64);  // volatile: not elided
    allocations = counting.allocations();
  }
  std::free(p);
  EXPECT_EQ(allocations, 1U);
}

TEST(ControllerAllocations, NoAllocationInAnyModeOrPath) {
  ControllerParams p;
  p.mode = ControlMode::active_ftc;
  p.input_delay_s = 3.0;  // tau_hat > d: the predictor's own history is in use too
  std::vector<Vec<1>> storage(TankController::storage_capacity(p, 2.0, 0.01));
  TankController c(TankModel(TankModelParams{}), p, storage, 2.0, 0.01);
  ControllerParams retuned = p;
  retuned.active.observer_bandwidth_rad_s = 1.0;
  std::uint64_t allocations = 0;
  double x = 0.3;
  double sink = 0.0;
  {
    const test::AllocationScope counting;
    for (int k = 0; k < 20'000; ++k) {
      if (k % 5000 == 100) c.set_mode(static_cast<ControlMode>((k / 5000) % 3));
      if (k == 7000) c.try_set_params(retuned);
      const bool nan = k % 101 == 7;
      const std::uint32_t elapsed = k % 997 == 5 ? 4U : 1U;
      const ControlOutput out = c.step(nan ? std::numeric_limits<double>::quiet_NaN() : x, elapsed);
      if (k % 13 == 0) c.record_applied(0.0);
      x += 0.01 * (out.u - 3.6e-5);
      sink += out.u + out.prediction_m + out.fault_rate_m_s;
    }
    allocations = counting.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(DiagnosisAllocations, NoAllocationOnAnyPath) {
  DiagnosisParams p;
  p.rig.sensor_noise_m = 1e-3;
  p.input_delay_s = 1.0;
  std::vector<Vec<1>> flow(Diagnoser::flow_storage(p));
  std::vector<Vec<1>> twin(Diagnoser::twin_storage(p));
  Diagnoser d(TankModel(TankModelParams{}), p, flow, twin);
  std::uint64_t allocations = 0;
  double sink = 0.0;
  {
    const test::AllocationScope counting;
    for (int k = 0; k < 20'000; ++k) {
      DiagnosisInput in;
      in.t_s = k * 0.01;
      in.fresh_level = k % 7 != 3;
      // Noise-like wiggle, a jump at 9000, a flatline after 15000.
      in.level_m = k > 15'000 ? 0.3 : 0.4 + 1e-3 * ((k * 7919) % 13 - 6) / 6.0 - (k > 9000 ? 0.2 : 0.0);
      in.level_delayed_m = in.level_m;
      in.commanded_flow_m3_s = 4e-5;
      in.flow_fresh = k % 2 == 0;
      in.reported_flow_m3_s = k > 5000 ? 2e-5 : 4e-5;
      in.lumped_fault = k > 12'000;
      in.setpoint_m = 0.4;
      if (k == 10'000) d.acknowledge();
      if (k == 11'000) {  // a reload's retune
        DiagnosisParams q = p;
        q.level_high_high_m = 0.55;
        q.pump_max_m3_s = 1.5e-4;
        if (!d.retune(q)) sink = std::nan("");
      }
      const DiagnosisOutput out = d.step(in);
      sink += out.residual_mass_m_s + out.residual_pump_m3_s;
    }
    allocations = counting.allocations();
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace tank::control
