// The RT loop plays an experiment (tankctl experiment run), cycle by cycle in
// simulated time: the schedule's setpoints and law switches reach the
// controller at their cycles, the end restores the configuration's, the
// sim driver's plant plays the faults and any other driver's are emulated
// (scaled or offset commands, an offset reading, never in the safe state),
// and a safety state or the operator aborts it.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string_view>
#include <vector>

#include "tank/config/config.hpp"
#include "fixed_level_driver.hpp"
#include "manual_loop.hpp"
#include "tank/daemon/rt_loop.hpp"
#include "tank/hil/sim_driver.hpp"

namespace tank::daemon {
namespace {

using control::ControlMode;
using control::SafetyState;
using experiment::ExperimentEnd;

config::Config base_config() {
  auto c = config::load_config(TANK_SOURCE_DIR "/config/tankd.json");
  c.loop.period_ms = 10.0;
  c.sim.step_s = 0.001;
  c.sim.x0_m = 0.39;
  return c;
}

// A rig without a simulated plant: its level is what the test says, and it
// records the pump command it is sent.
using RigDriver = test::FixedLevelDriver;

// The loop over `Driver`, run one cycle at a time at its period (simulated time).
template <class Driver>
struct Loop : test::ManualLoop<Driver> {
  using test::ManualLoop<Driver>::ManualLoop;
  std::uint64_t start(const ExperimentPlan& plan) {
    const std::uint64_t run = test::ManualLoop<Driver>::start(plan);
    EXPECT_NE(run, 0U) << "the slot was not free";
    return run;
  }
};

ExperimentPlan plan_for(const config::Config& c, double duration_s) {
  ExperimentPlan p;
  p.duration_s = duration_s;
  p.config_setpoint_m = c.control.setpoint_m;
  p.config_mode = c.control.mode;
  return p;
}

void add_setpoint(ExperimentPlan& p, double at_s, double m, double ramp_s = 0.0) {
  p.schedule.setpoint[p.schedule.setpoint_count++] = config::SetpointStep{at_s, m, ramp_s};
}
void add_mode(ExperimentPlan& p, double at_s, ControlMode law) {
  p.schedule.mode[p.schedule.mode_count++] = config::ModeSwitch{at_s, law};
}
config::FaultSpec& add_fault(ExperimentPlan& p, config::FaultType type, double start_s, double end_s) {
  config::FaultSpec& f = p.faults[p.fault_count++];
  f = config::FaultSpec{};
  f.type = type;
  f.start_s = start_s;
  f.end_s = end_s;
  return f;
}

// The cycle whose time since the start (k periods of 10 ms) is the first at or after at_s: the schedule's
// times sit between two cycles (x.xx5 s) so that no rounding decides which.
constexpr int cycle_at(double at_s) { return static_cast<int>(at_s * 100.0) + 1; }

TEST(ExperimentPlayback, SetpointStepsRampsAndLawSwitchesReachTheControllerAtTheirCyclesAndTheEndRestoresTheConfigs) {
  config::Config c = base_config();
  c.control.mode = ControlMode::active_ftc;
  c.control.setpoint_m = 0.4;
  Loop<RigDriver> m(c);
  for (int i = 0; i < 20; ++i) m.cycle();

  ExperimentPlan p = plan_for(c, 2.005);
  add_setpoint(p, 0.105, 0.2);
  add_setpoint(p, 1.005, 0.3, 0.5);  // a ramp 0.2 -> 0.3 over 0.5 s
  add_mode(p, 0.505, ControlMode::nominal);
  add_mode(p, 1.505, ControlMode::ftc);
  const std::uint64_t run = m.start(p);
  ASSERT_EQ(run, 1U);

  // Cycle k of the experiment runs at t = k * 10 ms since its start (k = 0: the start).
  std::vector<TelemetrySample> s;
  for (int k = 0; k <= 201; ++k) s.push_back(m.cycle());

  // Before the first entries, the config's setpoint and law hold.
  EXPECT_TRUE(s[0].experiment_active);
  EXPECT_EQ(s[0].experiment_run, 1U);
  EXPECT_DOUBLE_EQ(s[0].experiment_t_s, 0.0);
  EXPECT_DOUBLE_EQ(s[0].setpoint_m, 0.4);
  EXPECT_EQ(s[0].experiment_setpoint_entry, -1);
  EXPECT_DOUBLE_EQ(s[cycle_at(0.105) - 1].setpoint_m, 0.4);
  // The step, at its cycle.
  EXPECT_DOUBLE_EQ(s[cycle_at(0.105)].setpoint_m, 0.2);
  EXPECT_EQ(s[cycle_at(0.105)].experiment_setpoint_entry, 0);
  // The law switches, at their cycles.
  EXPECT_EQ(s[cycle_at(0.505) - 1].mode, ControlMode::active_ftc);
  EXPECT_EQ(s[cycle_at(0.505)].mode, ControlMode::nominal);
  EXPECT_EQ(s[cycle_at(1.505) - 1].mode, ControlMode::nominal);
  EXPECT_EQ(s[cycle_at(1.505)].mode, ControlMode::ftc);
  // The ramp: from 0.2 at 1.005 s to 0.3 at 1.505 s, linear in between.
  EXPECT_DOUBLE_EQ(s[cycle_at(1.005) - 1].setpoint_m, 0.2);
  EXPECT_EQ(s[cycle_at(1.005)].experiment_setpoint_entry, 1);
  EXPECT_NEAR(s[126].setpoint_m, 0.2 + 0.1 * (1.26 - 1.005) / 0.5, 1e-9);
  EXPECT_GT(s[126].setpoint_m, s[125].setpoint_m);
  EXPECT_DOUBLE_EQ(s[cycle_at(1.505)].setpoint_m, 0.3);
  EXPECT_DOUBLE_EQ(s[200].setpoint_m, 0.3);
  EXPECT_TRUE(s[200].experiment_active);
  EXPECT_EQ(s[200].experiment_ended, ExperimentEnd::none);

  // At duration_s (cycle 201: 2.01 s >= 2.005 s) it ends: the config's setpoint and law again.
  EXPECT_FALSE(s[201].experiment_active);
  EXPECT_EQ(s[201].experiment_ended, ExperimentEnd::completed);
  EXPECT_EQ(s[201].experiment_run, 1U);
  EXPECT_DOUBLE_EQ(s[201].setpoint_m, 0.4);
  EXPECT_EQ(s[201].mode, ControlMode::active_ftc);
  EXPECT_TRUE(std::isnan(s[201].experiment_t_s));
  EXPECT_EQ(m.loop.experiment_slot().state(), ExperimentSlot::State::free);
  const auto ended = m.take_events(LoopEvent::Type::experiment_ended);
  ASSERT_EQ(ended.size(), 1U);
  EXPECT_EQ(ended[0].experiment_end, ExperimentEnd::completed);
  EXPECT_EQ(ended[0].count, 1U);

  // The slot is free again: a second experiment gets the next number.
  ExperimentPlan q = plan_for(c, 0.5);
  add_setpoint(q, 0.0, 0.25);
  EXPECT_EQ(m.start(q), 2U);
  EXPECT_DOUBLE_EQ(m.cycle().setpoint_m, 0.25);
}

TEST(ExperimentPlayback, OneExperimentAtATime) {
  const config::Config c = base_config();
  Loop<RigDriver> m(c);
  m.start(plan_for(c, 10.0));
  EXPECT_EQ(m.loop.experiment_slot().claim(), nullptr) << "pending: not claimable";
  m.cycle();
  EXPECT_EQ(m.loop.experiment_slot().state(), ExperimentSlot::State::running);
  EXPECT_EQ(m.loop.experiment_slot().claim(), nullptr) << "running: not claimable";
}

TEST(ExperimentPlayback, TheOperatorsAbortEndsItAtTheNextCycleAndRestoresTheConfigsSetpoint) {
  config::Config c = base_config();
  c.control.setpoint_m = 0.4;
  Loop<RigDriver> m(c);
  ExperimentPlan p = plan_for(c, 100.0);
  add_setpoint(p, 0.0, 0.3);
  m.start(p);
  EXPECT_DOUBLE_EQ(m.cycle().setpoint_m, 0.3);
  ASSERT_TRUE(m.loop.experiment_slot().request_abort());
  const TelemetrySample s = m.cycle();
  EXPECT_FALSE(s.experiment_active);
  EXPECT_EQ(s.experiment_ended, ExperimentEnd::aborted_operator);
  EXPECT_DOUBLE_EQ(s.setpoint_m, 0.4);
  EXPECT_FALSE(m.loop.experiment_slot().request_abort()) << "none runs now";
}

TEST(ExperimentPlayback, ASafetyFaultStateAbortsItAndSaysSo) {
  config::Config c = base_config();
  c.control.setpoint_m = 0.4;
  Loop<RigDriver> m(c);
  for (int i = 0; i < 20; ++i) m.cycle();
  ExperimentPlan p = plan_for(c, 100.0);
  add_setpoint(p, 0.0, 0.3);
  m.start(p);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(m.cycle().experiment_active);
  m.take_events(LoopEvent::Type::experiment_ended);
  m.driver.valid = false;  // the sensor flags its samples invalid: the safety state sensor_invalid
  const TelemetrySample s = m.cycle();
  ASSERT_EQ(s.state, SafetyState::sensor_invalid);
  EXPECT_FALSE(s.experiment_active);
  EXPECT_EQ(s.experiment_ended, ExperimentEnd::aborted_safety);
  EXPECT_DOUBLE_EQ(m.cycle().setpoint_m, 0.4);
  const auto ended = m.take_events(LoopEvent::Type::experiment_ended);
  ASSERT_EQ(ended.size(), 1U);
  EXPECT_EQ(ended[0].experiment_end, ExperimentEnd::aborted_safety);
  EXPECT_EQ(ended[0].to, SafetyState::sensor_invalid);
}

TEST(ExperimentEmulation, ScalesAndOffsetsTheCommandTheDriverIsSentAndOffsetsTheReading) {
  config::Config c = base_config();
  c.control.setpoint_m = 0.45;  // above the level: the law asks for flow
  Loop<RigDriver> m(c);
  for (int i = 0; i < 50; ++i) m.cycle();
  ExperimentPlan p = plan_for(c, 10.0);
  p.emulate = true;
  add_fault(p, config::FaultType::loss_of_effectiveness, 0.205, 0.605).alpha = 0.5;
  add_fault(p, config::FaultType::additive, 0.705, 0.905).amplitude_m3_s = 1.0e-5;
  add_fault(p, config::FaultType::sensor_bias, 1.005, 1.205).offset_m = 0.001;
  m.start(p);
  std::vector<TelemetrySample> s;
  std::vector<double> sent;
  for (int k = 0; k < 130; ++k) {
    s.push_back(m.cycle());
    sent.push_back(m.driver.sent.flow_m3_s);
  }
  const double q_max = c.control.pump_max_m3_s;
  for (int k = 0; k < 130; ++k) {
    SCOPED_TRACE(k);
    const double flow = s[static_cast<std::size_t>(k)].flow_m3_s;  // the safety layer's: what the controller believes
    ASSERT_GT(flow, 0.0) << control::to_string(s[static_cast<std::size_t>(k)].state) << " "
                         << experiment::to_string(s[static_cast<std::size_t>(k)].experiment_ended);
    const config::FaultMask mask = s[static_cast<std::size_t>(k)].experiment_emulated;
    // Telemetry says what the driver was sent and what the sensor read.
    EXPECT_EQ(s[static_cast<std::size_t>(k)].experiment_sent_flow_m3_s, sent[static_cast<std::size_t>(k)]);
    EXPECT_EQ(s[static_cast<std::size_t>(k)].experiment_true_level_m, 0.38);
    if (k >= cycle_at(0.205) && k < cycle_at(0.605)) {
      EXPECT_DOUBLE_EQ(sent[static_cast<std::size_t>(k)], 0.5 * flow);
      EXPECT_EQ(mask, config::fault_bit(config::FaultType::loss_of_effectiveness));
    } else if (k >= cycle_at(0.705) && k < cycle_at(0.905)) {
      EXPECT_DOUBLE_EQ(sent[static_cast<std::size_t>(k)], std::min(flow + 1.0e-5, q_max));
      EXPECT_EQ(mask, config::fault_bit(config::FaultType::additive));
    } else {
      EXPECT_DOUBLE_EQ(sent[static_cast<std::size_t>(k)], flow);
    }
    if (k >= cycle_at(1.005) && k < cycle_at(1.205)) {
      EXPECT_DOUBLE_EQ(s[static_cast<std::size_t>(k)].level_m, 0.38 + 0.001) << "the reading the law used";
      EXPECT_EQ(mask, config::fault_bit(config::FaultType::sensor_bias));
    } else {
      EXPECT_DOUBLE_EQ(s[static_cast<std::size_t>(k)].level_m, 0.38);
    }
  }
}

TEST(ExperimentEmulation, EmulatedSensorNoiseHasItsStandardDeviationAndRepeatsWithTheRunsNumber) {
  config::Config c = base_config();
  c.control.setpoint_m = 0.38;
  // The same run number on two loops: the same draws.
  std::vector<std::vector<double>> readings(2);
  for (auto& r : readings) {
    Loop<RigDriver> m(c);
    for (int i = 0; i < 50; ++i) m.cycle();
    ExperimentPlan p = plan_for(c, 30.0);
    p.emulate = true;
    // 0.2 mm: within what the diagnosis's jump check is designed for, so that no safety state ends the run.
    add_fault(p, config::FaultType::sensor_noise, 0.005, 20.005).noise_m = 2e-4;
    m.start(p);
    for (int k = 0; k < 2100; ++k) {
      const TelemetrySample t = m.cycle();
      if (k >= cycle_at(0.005) && k < cycle_at(20.005)) {
        ASSERT_EQ(t.experiment_emulated, config::fault_bit(config::FaultType::sensor_noise)) << k;
        ASSERT_EQ(t.experiment_true_level_m, 0.38);
        r.push_back(t.level_m - 0.38);
      } else {
        ASSERT_EQ(t.level_m, 0.38) << k;
      }
    }
  }
  EXPECT_EQ(readings[0], readings[1]);
  ASSERT_EQ(readings[0].size(), 2000U);
  double sum = 0.0;
  double sum2 = 0.0;
  for (double d : readings[0]) {
    sum += d;
    sum2 += d * d;
  }
  const double n = static_cast<double>(readings[0].size());
  EXPECT_NEAR(sum / n, 0.0, 5 * 2e-4 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(sum2 / n - (sum / n) * (sum / n)), 2e-4, 0.16e-4);
}

TEST(ExperimentEmulation, NeverEmulatesIntoTheSafeState) {
  config::Config c = base_config();
  c.control.setpoint_m = 0.45;
  Loop<RigDriver> m(c);
  for (int i = 0; i < 50; ++i) m.cycle();
  ExperimentPlan p = plan_for(c, 10.0);
  p.emulate = true;
  add_fault(p, config::FaultType::additive, 0.0, 10.0).amplitude_m3_s = 5.0e-5;  // a pump offset throughout
  m.start(p);
  for (int i = 0; i < 10; ++i) {
    m.cycle();
    ASSERT_GT(m.driver.sent.flow_m3_s, 0.0);
  }
  // The safety layer decides flow 0: the driver gets exactly 0, no offset.
  m.driver.valid = false;
  const TelemetrySample s = m.cycle();
  ASSERT_NE(s.state, SafetyState::running);
  EXPECT_EQ(m.driver.sent.flow_m3_s, 0.0);
  EXPECT_TRUE(m.driver.sent.safe_state);
  EXPECT_FALSE(m.driver.sent.enable);
  EXPECT_EQ(s.experiment_ended, ExperimentEnd::aborted_safety);
  EXPECT_EQ(s.experiment_emulated, 0U);
  for (int i = 0; i < 5; ++i) {
    m.cycle();
    EXPECT_EQ(m.driver.sent.flow_m3_s, 0.0);
  }
}

TEST(ExperimentEmulation, AnEmulatedCommandStaysWithinZeroAndThePumpsMaximum) {
  config::Config c = base_config();
  c.control.setpoint_m = 0.5;
  Loop<RigDriver> m(c);
  for (int i = 0; i < 50; ++i) m.cycle();
  ExperimentPlan p = plan_for(c, 10.0);
  p.emulate = true;
  add_fault(p, config::FaultType::additive, 0.0, 0.105).amplitude_m3_s = 1.0;    // far above q_max
  add_fault(p, config::FaultType::additive, 0.105, 0.205).amplitude_m3_s = -1.0;  // far below 0
  m.start(p);
  for (int k = 0; k < 20; ++k) {
    m.cycle();
    SCOPED_TRACE(k);
    if (k < cycle_at(0.105)) {
      EXPECT_EQ(m.driver.sent.flow_m3_s, c.control.pump_max_m3_s);
    } else {
      EXPECT_EQ(m.driver.sent.flow_m3_s, 0.0);
    }
  }
}

TEST(ExperimentEmulation, AnOffsetReadingDoesNotHideAnOverflowFromTheSafetyLayer) {
  config::Config c = base_config();
  Loop<RigDriver> m(c);
  m.driver.level_m = c.safety.level_high_high_m - 0.002;  // just below high-high
  for (int i = 0; i < 50; ++i) ASSERT_EQ(m.cycle().state, SafetyState::running);
  ExperimentPlan p = plan_for(c, 10.0);
  p.emulate = true;
  add_fault(p, config::FaultType::sensor_bias, 0.0, 10.0).offset_m = -0.005;
  m.start(p);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(m.cycle().experiment_active);
  // The true level reaches high-high; the reading the law and the safety layer see is 5 mm lower.
  m.driver.level_m = c.safety.level_high_high_m + 0.0005;
  const TelemetrySample s = m.cycle();
  EXPECT_EQ(s.state, SafetyState::running) << "the offset reading is below high-high";
  EXPECT_EQ(m.driver.sent.flow_m3_s, 0.0);
  EXPECT_TRUE(m.driver.sent.safe_state) << "flow 0 as the safe state, by the true reading";
  EXPECT_EQ(s.experiment_ended, ExperimentEnd::aborted_safety);
  // The next cycle the true reading reaches the safety layer.
  EXPECT_EQ(m.cycle().state, SafetyState::high_high);
}

// The sim driver: its plant plays the faults, in simulated time, closed loop.
hil::SimDriverParams sim_params(const config::Config& c) { return hil::sim_driver_params_from(c); }

TEST(ExperimentOnTheSimDriver, ThePlantPlaysTheFaultsFromTheStartAndTheEndClearsThem) {
  const config::Config c = base_config();
  Loop<hil::SimDriver> m(c, sim_params(c));
  for (int i = 0; i < 20; ++i) m.cycle();
  ExperimentPlan p = plan_for(c, 1.005);
  add_fault(p, config::FaultType::loss_of_effectiveness, 0.305, std::numeric_limits<double>::infinity()).alpha = 0.7;
  m.start(p);
  std::vector<TelemetrySample> s;
  for (int k = 0; k <= 101; ++k) s.push_back(m.cycle());
  const config::FaultMask loe = config::fault_bit(config::FaultType::loss_of_effectiveness);
  EXPECT_EQ(s[cycle_at(0.305) - 2].plant_faults & loe, 0U);
  EXPECT_EQ(s[cycle_at(0.305) + 1].plant_faults & loe, loe);
  EXPECT_EQ(s[100].plant_faults & loe, loe);
  EXPECT_EQ(s[100].experiment_emulated, 0U) << "played by the plant, not emulated";
  EXPECT_EQ(s[101].experiment_ended, ExperimentEnd::completed);
  EXPECT_EQ(s[101].plant_faults & loe, 0U) << "a fault without end_s does not outlive the experiment";
}

TEST(ExperimentOnTheSimDriver, AFaultThePlantRefusesEndsItAtOnceAndSaysSo) {
  const config::Config c = base_config();
  Loop<hil::SimDriver> m(c, sim_params(c));
  // The plant's table of injected faults full (kMaxFaults), by hand.
  for (std::size_t i = 0; i < config::kMaxFaults; ++i) {
    RtCommand cmd;
    cmd.type = RtCommand::Type::inject_fault;
    cmd.fault.type = config::FaultType::leak;
    cmd.fault.area_m2 = 1e-9;
    ASSERT_TRUE(m.commands.push(cmd));
  }
  for (int i = 0; i < 5; ++i) m.cycle();
  ExperimentPlan p = plan_for(c, 10.0);
  add_setpoint(p, 0.0, 0.3);
  add_fault(p, config::FaultType::loss_of_effectiveness, 1.0, 2.0).alpha = 0.5;
  m.start(p);
  const TelemetrySample s = m.cycle();
  EXPECT_FALSE(s.experiment_active);
  EXPECT_EQ(s.experiment_ended, ExperimentEnd::fault_rejected);
  EXPECT_DOUBLE_EQ(s.setpoint_m, c.control.setpoint_m) << "its schedule never played";
  const auto ended = m.take_events(LoopEvent::Type::experiment_ended);
  ASSERT_EQ(ended.size(), 1U);
  EXPECT_EQ(ended[0].experiment_end, ExperimentEnd::fault_rejected);
}

TEST(ExperimentOnTheSimDriver, TheLevelFollowsTheScheduleClosedLoop) {
  config::Config c = base_config();
  c.control.setpoint_m = 0.4;
  Loop<hil::SimDriver> m(c, sim_params(c));
  ExperimentPlan p = plan_for(c, 120.0);
  add_setpoint(p, 0.0, 0.4);
  add_setpoint(p, 40.0, 0.3);
  add_setpoint(p, 80.0, 0.35, 10.0);
  m.start(p);
  std::vector<TelemetrySample> s;
  for (int k = 0; k < 12000; ++k) s.push_back(m.cycle());
  // Each hold's last second: the level is at its setpoint (within 5 mm).
  for (const auto& [k, target] : {std::pair{3999, 0.4}, std::pair{7999, 0.3}, std::pair{11999, 0.35}}) {
    SCOPED_TRACE(k);
    ASSERT_TRUE(s[static_cast<std::size_t>(k)].experiment_active);
    EXPECT_DOUBLE_EQ(s[static_cast<std::size_t>(k)].setpoint_m, target);
    EXPECT_NEAR(s[static_cast<std::size_t>(k)].level_m, target, 0.005);
  }
  EXPECT_EQ(m.cycle().experiment_ended, ExperimentEnd::completed);
}

}  // namespace
}  // namespace tank::daemon
