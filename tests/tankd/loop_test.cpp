// The RT loop with the simulated plant in-process: period, safety reactions
// through the sim driver, stop behaviour.
#include "tank/daemon/rt_loop.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "reload.hpp"
#include "tank/config/supervision.hpp"
#include "tank/hil/sim_driver.hpp"
#include "tank/sys/clock.hpp"
#include "temp_dir.hpp"
#include "fixed_level_driver.hpp"
#include "manual_loop.hpp"

namespace tank::daemon {
namespace {

using namespace std::chrono_literals;
using control::SafetyState;

config::Config base_config(double period_ms) {
  auto c = config::load_config(TANK_SOURCE_DIR "/config/tankd.json");
  c.loop.period_ms = period_ms;
  c.sim.step_s = std::min(0.001, period_ms * 1e-3);
  c.sim.x0_m = 0.39;  // start near the setpoint: the loop runs in real time
  return c;
}

// The loop, its driver and its rings, started; collects telemetry.
struct Harness {
  static hil::SimDriverParams params(const config::Config& c, config::Scenario scenario) {
    hil::SimDriverParams p = hil::sim_driver_params_from(c);
    p.scenario = std::move(scenario);
    return p;
  }

  explicit Harness(const config::Config& c, config::Scenario scenario = {})
      : config(c), driver(params(c, std::move(scenario))), loop(c, driver, LoopChannels{telemetry, commands, events}) {
    driver.configure();
    driver.activate(sys::monotonic_ns());
  }
  ~Harness() {
    loop.request_stop();
    loop.join();
  }
  void start() { loop.start(); }

  // Pops telemetry for `d`, keeping every sample.
  void collect(std::chrono::milliseconds d) {
    const auto until = std::chrono::steady_clock::now() + d;
    while (std::chrono::steady_clock::now() < until) {
      drain();
      std::this_thread::sleep_for(2ms);
    }
    drain();
  }
  void drain() {
    TelemetrySample s;
    while (telemetry.pop(s)) samples.push_back(s);
  }
  // Waits until a sample satisfies `pred` (or the timeout); returns its index or -1.
  template <class Pred>
  long wait_for(Pred pred, std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    std::size_t checked = samples.size();
    while (std::chrono::steady_clock::now() < until) {
      drain();
      for (; checked < samples.size(); ++checked) {
        if (pred(samples[checked])) return static_cast<long>(checked);
      }
      std::this_thread::sleep_for(1ms);
    }
    return -1;
  }
  void inject(config::FaultType type, double end_s = std::numeric_limits<double>::infinity(), double amplitude = 0.0) {
    RtCommand cmd;
    cmd.type = RtCommand::Type::inject_fault;
    cmd.fault.type = type;
    cmd.fault.start_s = 0.0;
    cmd.fault.end_s = end_s;
    cmd.fault.amplitude_m3_s = amplitude;
    ASSERT_TRUE(commands.push(cmd));
  }

  config::Config config;
  SpscRing<TelemetrySample> telemetry{1 << 16};
  SpscRing<RtCommand> commands{64};
  SpscRing<LoopEvent> events{1024};
  hil::SimDriver driver;
  RtLoop loop;
  std::vector<TelemetrySample> samples;
};

void expect_period_held(double period_ms) {
  // GIVEN the loop at `period_ms` on the sim driver
  Harness h(base_config(period_ms));
  h.start();
  // WHEN it runs 5 s
  h.collect(5000ms);
  ASSERT_GT(h.samples.size(), 10U);
  // THEN the mean period over the run is within 1 % of the configured one.
  // Deadlines, not executed cycles: an overrun skips cycles (counted) and
  // keeps the schedule, so the period is elapsed time over deadlines passed.
  const auto& first = h.samples.front();
  const auto& last = h.samples.back();
  const double cycles = static_cast<double>((last.cycle + last.overruns) - (first.cycle + first.overruns));
  const double mean_period_ms = static_cast<double>(last.t_ns - first.t_ns) / cycles * 1e-6;
  EXPECT_NEAR(mean_period_ms, period_ms, 0.01 * period_ms);
  const auto lat = h.loop.latency().summary();
  // Overruns are reported, not asserted: they depend on the machine.
  std::printf("[ period %.1f ms ] mean %.4f ms over %.0f cycles, overruns %llu, rt %s, latency p50 %.0f us p99 %.0f us max %.0f us\n",
              period_ms, mean_period_ms, cycles, static_cast<unsigned long long>(h.loop.overruns()),
              h.loop.rt_outcome().fifo ? "yes" : "no", lat.p50_us, lat.p99_us, lat.max_us);
}

TEST(RtLoop, HoldsA10msPeriod) { expect_period_held(10.0); }
TEST(RtLoop, HoldsA1msPeriod) { expect_period_held(1.0); }

TEST(RtLoop, StartsInTheSafeStateAndRunsOnceASampleArrives) {
  // GIVEN a silent sensor for the first 0.3 s of plant time
  config::Scenario sc;
  sc.duration_s = 1e6;
  sc.faults.push_back(config::FaultSpec{config::FaultType::sensor_silence, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0});
  Harness h(base_config(10.0), sc);
  h.start();
  // THEN the first cycles command flow 0 in startup, and running follows
  const long first_running = h.wait_for([](const TelemetrySample& s) { return s.state == SafetyState::running; }, 3000ms);
  ASSERT_GE(first_running, 1);
  for (long i = 0; i < first_running; ++i) {
    EXPECT_EQ(h.samples[static_cast<std::size_t>(i)].state, SafetyState::startup);
    EXPECT_EQ(h.samples[static_cast<std::size_t>(i)].flow_m3_s, 0.0);
  }
}

TEST(RtLoop, SensorSilenceTimesOutToFlowZeroWithinTheTimeoutAndRecovers) {
  Harness h(base_config(10.0));
  h.start();
  ASSERT_GE(h.wait_for([](const TelemetrySample& s) { return s.state == SafetyState::running; }, 2000ms), 0);
  // WHEN the sensor goes silent for 0.5 s
  h.inject(config::FaultType::sensor_silence, 0.5);
  const long timeout_at =
      h.wait_for([](const TelemetrySample& s) { return s.state == SafetyState::sensor_timeout; }, 2000ms);
  ASSERT_GE(timeout_at, 0);
  // THEN flow 0 once the newest sample is older than sensor_timeout_ms (100 ms) ...
  const auto& t = h.samples[static_cast<std::size_t>(timeout_at)];
  EXPECT_EQ(t.flow_m3_s, 0.0);
  EXPECT_GT(t.sensor_age_ms, 100.0);
  EXPECT_LT(t.sensor_age_ms, 100.0 + 2 * 10.0 + 5.0);
  // ... and the loop returns to running by itself when samples come back
  ASSERT_GE(h.wait_for([](const TelemetrySample& s) { return s.state == SafetyState::running; }, 3000ms), timeout_at);
}

TEST(RtLoop, InvalidAndNaNSamplesGiveFlowZero) {
  for (auto [type, state] : {std::pair{config::FaultType::sensor_invalid, SafetyState::sensor_invalid},
                             std::pair{config::FaultType::sensor_nan, SafetyState::sensor_nan}}) {
    Harness h(base_config(10.0));
    h.start();
    ASSERT_GE(h.wait_for([](const TelemetrySample& s) { return s.state == SafetyState::running; }, 2000ms), 0);
    h.inject(type, 0.3);
    const long at = h.wait_for([st = state](const TelemetrySample& s) { return s.state == st; }, 2000ms);
    ASSERT_GE(at, 0) << config::to_string(type);
    EXPECT_EQ(h.samples[static_cast<std::size_t>(at)].flow_m3_s, 0.0);
    ASSERT_GE(h.wait_for([](const TelemetrySample& s) { return s.state == SafetyState::running; }, 3000ms), at);
  }
}

TEST(RtLoop, HighHighLevelStopsThePump) {
  // GIVEN the tank near the high-high limit and an additive fault that overfills it
  auto c = base_config(10.0);
  c.sim.x0_m = 0.58;
  c.model.delay_s = 0.0;
  Harness h(c);
  h.start();
  h.inject(config::FaultType::additive, std::numeric_limits<double>::infinity(), 5e-4);
  const long at = h.wait_for([](const TelemetrySample& s) { return s.state == SafetyState::high_high; }, 5000ms);
  ASSERT_GE(at, 0);
  const auto& s = h.samples[static_cast<std::size_t>(at)];
  EXPECT_GE(s.level_m, c.safety.level_high_high_m);
  EXPECT_EQ(s.flow_m3_s, 0.0);
}

TEST(RtLoop, StopWritesFlowZeroLast) {
  Harness h(base_config(10.0));
  h.start();
  ASSERT_GE(h.wait_for([](const TelemetrySample& s) { return s.state == SafetyState::running && s.flow_m3_s > 0.0; },
                       3000ms),
            0);
  h.loop.request_stop();
  h.loop.join();
  h.drain();
  EXPECT_EQ(h.samples.back().state, SafetyState::stopped);
  EXPECT_EQ(h.samples.back().flow_m3_s, 0.0);
  EXPECT_EQ(h.driver.delivered_flow_m3_s(), 0.0);
  EXPECT_FALSE(h.driver.active()) << "deactivated after the last cycle";
}

TEST(RtLoop, CommandsChangeSetpointAndModeAtTheNextCycle) {
  Harness h(base_config(10.0));
  h.start();
  RtCommand cmd;
  cmd.type = RtCommand::Type::set_setpoint;
  cmd.setpoint_m = 0.35;
  ASSERT_TRUE(h.commands.push(cmd));
  cmd.type = RtCommand::Type::set_mode;
  cmd.mode = control::ControlMode::nominal;
  ASSERT_TRUE(h.commands.push(cmd));
  EXPECT_GE(h.wait_for(
                [](const TelemetrySample& s) { return s.setpoint_m == 0.35 && s.mode == control::ControlMode::nominal; },
                2000ms),
            0);
}

TEST(RtLoop, StallHookStopsCycleProgressAndCountsOverruns) {
  Harness h(base_config(10.0));
  h.start();
  h.collect(100ms);
  RtCommand cmd;
  cmd.type = RtCommand::Type::stall_loop;
  cmd.stall_ns = 300'000'000;
  ASSERT_TRUE(h.commands.push(cmd));
  std::this_thread::sleep_for(50ms);
  const auto c0 = h.loop.cycles();
  std::this_thread::sleep_for(150ms);
  EXPECT_EQ(h.loop.cycles(), c0) << "no progress while stalled";
  h.collect(400ms);
  EXPECT_GT(h.loop.cycles(), c0);
  EXPECT_GE(h.loop.overruns(), 25U) << "about 30 cycles were skipped";
}

// A driver whose samples are always fresh and whose bus counters the test
// sets: the loop's reaction to the driver's babbling flag, cycle by cycle.
using FakeBusDriver = test::FixedLevelDriver;

using ManualLoop = test::ManualLoop<FakeBusDriver>;

TEST(RtLoop, AppliesAtMostSixteenCommandsPerCycleAndTheRestInTheNextCycles) {
  ManualLoop m(base_config(10.0));
  // 40 setpoints queued at once (0.100, 0.101, ... 0.139 m).
  for (int i = 0; i < 40; ++i) {
    RtCommand cmd;
    cmd.type = RtCommand::Type::set_setpoint;
    cmd.setpoint_m = 0.100 + 0.001 * i;
    ASSERT_TRUE(m.commands.push(cmd));
  }
  const auto applied = [&m] {
    std::size_t n = 0;
    for (const LoopEvent& e : m.take_events()) n += e.type == LoopEvent::Type::command_applied ? 1 : 0;
    return n;
  };
  TelemetrySample s = m.cycle();
  EXPECT_EQ(applied(), RtLoop::kMaxCommandsPerCycle);
  EXPECT_NEAR(s.setpoint_m, 0.115, 1e-12) << "the 16th, in order";
  s = m.cycle();
  EXPECT_EQ(applied(), 16U);
  EXPECT_NEAR(s.setpoint_m, 0.131, 1e-12);
  s = m.cycle();
  EXPECT_EQ(applied(), 8U);
  EXPECT_NEAR(s.setpoint_m, 0.139, 1e-12);
  m.cycle();
  EXPECT_EQ(applied(), 0U);
}

TEST(RtLoop, ABabblingBusGivesFlowZeroWithItsEventsAndRecoversAfterTheRecoverySamples) {
  config::Config c = base_config(10.0);
  c.safety.recovery_samples = 5;
  ManualLoop m(c);
  TelemetrySample s;
  for (int i = 0; i < 20; ++i) s = m.cycle();
  ASSERT_EQ(s.state, SafetyState::running);
  ASSERT_GT(m.driver.sent.flow_m3_s, 0.0);
  m.take_events();

  // The driver reports a node babbling on the sensor's ID.
  m.driver.bus.babbling = true;
  m.driver.bus.babble_events = 1;
  m.driver.bus.babble_cause = static_cast<std::uint8_t>(drivers::BabbleCause::bound);
  m.driver.bus.sensor_frames_hz = 9100.0;
  s = m.cycle();
  EXPECT_EQ(s.state, SafetyState::babbling);
  EXPECT_EQ(s.flow_m3_s, 0.0);
  EXPECT_EQ(m.driver.sent.flow_m3_s, 0.0) << "written to the pump in the same cycle";
  EXPECT_TRUE(s.bus.babbling);
  std::vector<LoopEvent> ev = m.take_events();
  ASSERT_EQ(ev.size(), 2U);
  EXPECT_EQ(ev[0].type, LoopEvent::Type::babbling_started);
  EXPECT_EQ(ev[0].count, 1U);
  EXPECT_EQ(ev[0].babble_cause, drivers::BabbleCause::bound);
  EXPECT_DOUBLE_EQ(ev[0].sensor_frames_hz, 9100.0);
  EXPECT_EQ(ev[1].type, LoopEvent::Type::state_changed);
  EXPECT_EQ(ev[1].to, SafetyState::babbling);
  for (int i = 0; i < 30; ++i) EXPECT_EQ(m.cycle().flow_m3_s, 0.0);
  EXPECT_TRUE(m.take_events().empty()) << "one event per edge";

  // It stops: the loop says so, and runs after recovery_samples good samples.
  m.driver.bus.babbling = false;
  s = m.cycle();
  ev = m.take_events();
  ASSERT_EQ(ev.size(), 1U);
  EXPECT_EQ(ev[0].type, LoopEvent::Type::babbling_ended);
  EXPECT_EQ(s.state, SafetyState::babbling);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(m.cycle().state, SafetyState::babbling);
  s = m.cycle();
  EXPECT_EQ(s.state, SafetyState::running) << "the 5th good sample after the flood";
  EXPECT_GT(m.driver.sent.flow_m3_s, 0.0);
}

// A reload as the daemon makes it (Reloader on a file) reaches the law, the safety layer and the diagnosis in
// the loop's next cycle; a change the loop refuses changes nothing and blocks no later one.
TEST(RtLoop, AReloadReachesTheLawAndTheDiagnosisInTheNextCycleAndARefusalBlocksNothing) {
  // GIVEN a loop (driven cycle by cycle: not started) and the daemon's reloader on a file with a new setpoint and
  // high-high level
  const config::Config c = base_config(10.0);
  Harness h(c);
  config::Config running = c;
  const test::TempDir dir("tankd-reload");
  nlohmann::json file = nlohmann::json::parse(std::ifstream(TANK_SOURCE_DIR "/config/tankd.json"));
  file["control"]["setpoint_m"] = 0.35;
  file["safety"]["level_high_high_m"] = 0.58;
  dir.write("tankd.json", file.dump());
  Reloader reloader(dir.file("tankd.json"), running, [&](const RtCommand& cmd) { return h.commands.push(cmd); });
  auto cycle = [&] {
    const std::int64_t now = sys::monotonic_ns();
    h.loop.run_cycle(now, now);
    h.drain();
  };
  auto events_of = [&](LoopEvent::Type type) {
    int n = 0;
    LoopEvent e;
    while (h.events.pop(e)) n += e.type == type && e.command == RtCommand::Type::set_params ? 1 : 0;
    return n;
  };
  cycle();
  EXPECT_DOUBLE_EQ(h.loop.diagnosis_params().level_high_high_m, 0.6);
  ASSERT_NE(h.samples.back().setpoint_m, 0.35);
  // WHEN the file is reloaded THEN the reloader says so, and the very next cycle runs it, everywhere
  const ReloadResult r = reloader.reload("test");
  ASSERT_TRUE(r.ok()) << (r.problems.empty() ? "" : r.problems.front());
  cycle();
  EXPECT_EQ(events_of(LoopEvent::Type::command_applied), 1);
  EXPECT_DOUBLE_EQ(h.samples.back().setpoint_m, 0.35);
  EXPECT_DOUBLE_EQ(h.loop.diagnosis_params().level_high_high_m, 0.58) << "the diagnosis's twin limit moved too";
  // WHEN a change the loop cannot take (a restart-only diagnosis parameter) comes THEN it is refused whole
  RtCommand refused;
  refused.type = RtCommand::Type::set_params;
  refused.law = running.control;
  refused.law.setpoint_m = 0.3;
  refused.safety = config::safety_params_from(running);
  refused.diagnosis = h.loop.diagnosis_params();
  refused.diagnosis.step_s *= 2.0;
  ASSERT_TRUE(h.commands.push(refused));
  cycle();
  EXPECT_EQ(events_of(LoopEvent::Type::command_rejected), 1);
  EXPECT_DOUBLE_EQ(h.samples.back().setpoint_m, 0.35) << "nothing of it was applied";
  // AND the next reload still applies
  file["control"]["setpoint_m"] = 0.42;
  dir.write("tankd.json", file.dump());
  ASSERT_TRUE(reloader.reload("test").ok());
  cycle();
  EXPECT_EQ(events_of(LoopEvent::Type::command_applied), 1);
  EXPECT_DOUBLE_EQ(h.samples.back().setpoint_m, 0.42);
}

}  // namespace
}  // namespace tank::daemon
