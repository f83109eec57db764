// One supervised cycle (supervisor.hpp): the law, the diagnosis and the
// safety layer wired together, on a fake clock and a small tank.
#include "tank/control/supervisor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace tank::control {
namespace {

constexpr double kStep = 0.01;
constexpr std::int64_t kStepNs = 10'000'000;

struct Rig {
  explicit Rig(PumpStatusMode mode = PumpStatusMode::optional, std::int64_t pump_timeout_ns = 250'000'000)
      : storage(TankController::storage_capacity(law_params(), 2.0, kStep)),
        controller(TankModel(TankModelParams{}), law_params(), storage, 2.0, kStep),
        flow(Diagnoser::flow_storage(diag_params())),
        twin(Diagnoser::twin_storage(diag_params())),
        diagnoser(TankModel(TankModelParams{}), diag_params(), flow, twin),
        safety(SafetyParams{}),
        supervisor(controller, diagnoser, safety, mode, pump_timeout_ns),
        plant_storage(DelayLine<1>::required_capacity(2.0, kStep)),
        plant_line(plant_storage, 2.0, kStep) {
    plant_line.push(Vec<1>{x});
  }
  static ControllerParams law_params() {
    ControllerParams p;
    p.mode = ControlMode::active_ftc;
    p.setpoint_m = 0.4;
    return p;
  }
  static DiagnosisParams diag_params() {
    DiagnosisParams p;
    p.rig.sensor_noise_m = 1e-3;
    p.rig.flow_noise_m3_s = 1e-7;
    p.step_s = kStep;
    return p;
  }

  // One cycle: sense, supervise, send, and the plant advances.
  SupervisorOutput cycle() {
    now += kStepNs;
    SupervisorInput in;
    in.now_ns = now;
    in.have_sample = true;
    in.new_sample = true;
    in.level_m = stuck ? held : x + noise(rng) * 1e-3;
    held = in.level_m;
    in.sample_stamp_ns = now;
    in.sample_valid = true;
    if (report) {
      in.pump_status_seen = true;
      in.pump_flow_m3_s = delivered;
      in.pump_stamp_ns = now;
      in.pump_fault_bits = pump_bits;
      in.pump_reports_timeout = reports_timeout;
      in.pump_command_timeout_ms = pump_timeout_ms;
    }
    in.foreign_commander = foreign;
    const SupervisorOutput out = supervisor.step(in);
    supervisor.sent(out.decision.flow_m3_s, true);
    delivered = out.decision.flow_m3_s;
    const double xd = plant_line.delayed()(0);
    const TankModel m{TankModelParams{}};
    x = std::max(x + kStep * (m.f(xd) + m.g(xd) * delivered), 0.0);
    plant_line.push(Vec<1>{x});
    return out;
  }

  std::vector<Vec<1>> storage;
  TankController controller;
  std::vector<Vec<1>> flow, twin;
  Diagnoser diagnoser;
  SafetyLayer safety;
  Supervisor supervisor;
  std::vector<Vec<1>> plant_storage;
  DelayLine<1> plant_line;
  std::mt19937_64 rng{3};
  std::normal_distribution<double> noise{0.0, 1.0};
  std::int64_t now{1'000'000'000};
  double x{0.4};
  double held{0.4};
  double delivered{0.0};
  bool stuck{false};
  bool report{true};
  std::uint8_t pump_bits{0};
  bool reports_timeout{true};
  std::uint32_t pump_timeout_ms{250};
  bool foreign{false};
};

TEST(Supervisor, CommandsThatCannotBeSentCountAsTheLastSentUntilThePumpsTimeoutThenAsZero) {
  Rig rig;
  for (int k = 0; k < 1000; ++k) rig.cycle();
  const double held = rig.supervisor.applied_flow_m3_s();
  ASSERT_GT(held, 0.0) << "holding 0.4 m takes a flow";
  // The bus goes down: the loop's commands are not sent. The pump holds the
  // last one for its timeout (250 ms, 25 cycles), then stops.
  for (int k = 1; k <= 40; ++k) {
    rig.now += kStepNs;
    SupervisorInput in;
    in.now_ns = rig.now;
    in.have_sample = true;
    in.level_m = rig.held;
    in.sample_stamp_ns = rig.now - static_cast<std::int64_t>(k) * kStepNs;
    in.sample_valid = true;
    in.driver_available = false;
    const SupervisorOutput out = rig.supervisor.step(in);
    rig.supervisor.sent(out.decision.flow_m3_s, false);
    if (k <= 25) {
      EXPECT_EQ(rig.supervisor.applied_flow_m3_s(), held) << "cycle " << k << ": the pump still runs on it";
    } else {
      EXPECT_EQ(rig.supervisor.applied_flow_m3_s(), 0.0) << "cycle " << k << ": the pump timed out";
    }
  }
}

TEST(Supervisor, AStuckSensorStopsThePumpAndTheTankDoesNotOverfill) {
  Rig rig;
  for (int k = 0; k < 3000; ++k) ASSERT_EQ(rig.cycle().decision.state, SafetyState::running) << k;
  rig.stuck = true;
  double top = 0.0;
  SafetyState state = SafetyState::running;
  int stopped_after = -1;
  for (int k = 0; k < 2000; ++k) {
    const auto out = rig.cycle();
    top = std::max(top, rig.x);
    state = out.decision.state;
    if (stopped_after < 0 && out.decision.flow_m3_s == 0.0) stopped_after = k;
  }
  EXPECT_EQ(state, SafetyState::sensor_flatline);
  EXPECT_GE(stopped_after, 0);
  EXPECT_LT(stopped_after, 500) << "flow 0 within 5 s of the flatline";
  EXPECT_LT(top, 0.4 + 0.020);
}

TEST(Supervisor, APumpReportingAFaultOfItsOwnGetsFlowZero) {
  Rig rig;
  for (int k = 0; k < 500; ++k) rig.cycle();
  rig.pump_bits = 1;
  const auto out = rig.cycle();
  EXPECT_EQ(out.decision.state, SafetyState::pump_fault);
  EXPECT_EQ(out.decision.flow_m3_s, 0.0);
}

TEST(Supervisor, APumpReportingACommandTimeoutAboveTheBoundOrNoneGetsFlowZero) {
  Rig rig;
  for (int k = 0; k < 500; ++k) ASSERT_EQ(rig.cycle().decision.state, SafetyState::running) << k;
  rig.pump_timeout_ms = kMaxPumpCommandTimeoutMs;
  EXPECT_EQ(rig.cycle().decision.state, SafetyState::running) << "at the bound: accepted";
  // WHEN the pump's timeout changes to one it would hold longer
  rig.pump_timeout_ms = kMaxPumpCommandTimeoutMs + 10;
  auto out = rig.cycle();
  EXPECT_EQ(out.decision.state, SafetyState::pump_timeout_too_long);
  EXPECT_EQ(out.decision.flow_m3_s, 0.0);
  rig.pump_timeout_ms = 0;  // none: it holds its command for ever
  EXPECT_EQ(rig.cycle().decision.state, SafetyState::pump_timeout_too_long);
  // A pump whose report carries no timeout (the simulated plants') is not judged on it.
  rig.reports_timeout = false;
  for (int k = 0; k < 50; ++k) out = rig.cycle();  // the recovery samples
  EXPECT_EQ(out.decision.state, SafetyState::running);
}

TEST(Supervisor, AForeignCommanderGetsFlowZero) {
  Rig rig;
  for (int k = 0; k < 500; ++k) rig.cycle();
  rig.foreign = true;
  const auto out = rig.cycle();
  EXPECT_EQ(out.decision.state, SafetyState::foreign_commander);
  EXPECT_EQ(out.decision.flow_m3_s, 0.0);
}

TEST(Supervisor, ARequiredPumpStatusThatStopsArrivingIsAFault) {
  Rig rig(PumpStatusMode::required);
  for (int k = 0; k < 500; ++k) ASSERT_EQ(rig.cycle().decision.state, SafetyState::running);
  rig.report = false;
  SupervisorOutput out;
  for (int k = 0; k < 12; ++k) out = rig.cycle();  // the last report is now older than the 100 ms timeout
  EXPECT_EQ(out.decision.state, SafetyState::pump_status_missing);
  EXPECT_FALSE(out.pump_status_fresh);
}

TEST(Supervisor, AnAbsentPumpStatusIsIgnoredEvenWhenFramesCome) {
  Rig rig(PumpStatusMode::absent);
  for (int k = 0; k < 500; ++k) rig.cycle();
  rig.pump_bits = 1;
  const auto out = rig.cycle();
  EXPECT_EQ(out.decision.state, SafetyState::running);
  EXPECT_FALSE(out.pump_status_fresh);
}

TEST(Supervisor, AcknowledgeReleasesTheLatchAndTheVerdict) {
  Rig rig;
  for (int k = 0; k < 3000; ++k) rig.cycle();
  rig.stuck = true;
  for (int k = 0; k < 200; ++k) rig.cycle();
  EXPECT_EQ(rig.safety.latched(), SafetyState::sensor_flatline);
  rig.stuck = false;
  EXPECT_TRUE(rig.supervisor.acknowledge());
  EXPECT_EQ(rig.diagnoser.output().sensor, SensorVerdict::ok);
  SupervisorOutput out;
  for (int k = 0; k < 100; ++k) out = rig.cycle();
  EXPECT_EQ(out.decision.state, SafetyState::running) << "a healthy sensor runs again after the acknowledgement";
  EXPECT_FALSE(rig.supervisor.acknowledge()) << "nothing latched";
}

}  // namespace
}  // namespace tank::control
