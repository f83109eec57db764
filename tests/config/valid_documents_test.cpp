// Valid documents: the shipped config and scenarios load with the documented
// values, partial sections keep the other defaults, the loaders name a missing
// file, and monitor.listen's address form.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "config_test_support.hpp"
#include "tank/config/config.hpp"

namespace {

using namespace tank::config::validation_test;

// ---------------------------------------------------------------------------
// Valid documents.

void expect_documented_defaults(const Config& c) {
  EXPECT_DOUBLE_EQ(c.model.tank.tank_area_m2, 0.0154);
  EXPECT_DOUBLE_EQ(c.model.tank.outlet_area_m2, 2.0e-5);
  EXPECT_DOUBLE_EQ(c.model.tank.inlet_gain_coeffs[0], 0.68);
  EXPECT_DOUBLE_EQ(c.model.tank.inlet_gain_coeffs[1], -0.6614);
  EXPECT_DOUBLE_EQ(c.model.tank.inlet_gain_coeffs[2], 0.7857);
  EXPECT_DOUBLE_EQ(c.model.tank.gravity_m_s2, 9.81);
  EXPECT_DOUBLE_EQ(c.model.delay_s, 2.0);
  EXPECT_EQ(c.control.mode, tank::control::ControlMode::active_ftc);
  EXPECT_DOUBLE_EQ(c.control.setpoint_m, 0.4);
  EXPECT_DOUBLE_EQ(c.control.gain_k, 0.2);
  EXPECT_DOUBLE_EQ(c.control.gamma_gain, 1.0);
  EXPECT_DOUBLE_EQ(c.control.pump_max_m3_s, 2.0e-4);
  EXPECT_DOUBLE_EQ(c.sim.x0_m, 0.0);
  EXPECT_DOUBLE_EQ(c.sim.input_delay_s, 0.0);
  EXPECT_DOUBLE_EQ(c.sim.sensor_noise_m, 0.0);
  EXPECT_EQ(c.sim.seed, 1U);
  EXPECT_DOUBLE_EQ(c.sim.step_s, 1.0e-3);
}

TEST(ShippedConfig, LoadsWithTheDocumentedDefaults) {
  const Config c = tank::config::load_config(kSourceDir / "config" / "tankd.json");
  expect_documented_defaults(c);
}

TEST(ShippedConfig, EqualsTheStructDefaults) {
  // The struct defaults and the shipped file must tell the same story.
  expect_documented_defaults(Config{});
}

TEST(ParseConfig, EmptyObjectKeepsEveryDefault) { expect_documented_defaults(tank::config::parse_config("{}")); }

TEST(ParseConfig, PartialSectionsOverrideOnlyTheirKeys) {
  const Config c = tank::config::parse_config(
      R"({"$schema": "tankd.schema.json", "control": {"mode": "nominal", "setpoint_m": 0.3},
          "sim": {"seed": 18446744073709551615}})");
  EXPECT_EQ(c.control.mode, tank::control::ControlMode::nominal);
  EXPECT_DOUBLE_EQ(c.control.setpoint_m, 0.3);
  EXPECT_DOUBLE_EQ(c.control.gain_k, 0.2);
  EXPECT_EQ(c.sim.seed, std::numeric_limits<std::uint64_t>::max());
  EXPECT_DOUBLE_EQ(c.model.tank.tank_area_m2, 0.0154);
}

TEST(ParseConfig, DiagnosisNoiseIsTheSimulatedRigsUnlessDeclared) {
  Config c = tank::config::parse_config(R"({"sim": {"sensor_noise_m": 0.002, "flow_noise_m3_s": 1e-6}})");
  EXPECT_DOUBLE_EQ(c.diagnosis.sensor_noise_m, 0.002) << "absent: sim.sensor_noise_m";
  EXPECT_DOUBLE_EQ(c.diagnosis.flow_noise_m3_s, 1e-6) << "absent: sim.flow_noise_m3_s";
  EXPECT_DOUBLE_EQ(c.diagnosis.sensor_resolution_m, 1e-6);
  EXPECT_DOUBLE_EQ(c.diagnosis.twin_margin_m, 0.05);
  EXPECT_EQ(c.diagnosis.on_pump_fault, tank::control::FaultReaction::accommodate);
  c = tank::config::parse_config(
      R"({"sim": {"sensor_noise_m": 0.002}, "diagnosis": {"sensor_noise_m": 0, "flow_noise_m3_s": 3e-6,
          "on_leak": "stop"}})");
  EXPECT_DOUBLE_EQ(c.diagnosis.sensor_noise_m, 0.0) << "declared: the key, even 0";
  EXPECT_DOUBLE_EQ(c.diagnosis.flow_noise_m3_s, 3e-6);
  EXPECT_EQ(c.diagnosis.on_leak, tank::control::FaultReaction::stop);
  EXPECT_EQ(c.diagnosis.on_pump_fault, tank::control::FaultReaction::accommodate);
}

TEST(ParseConfig, PumpKeysDefaultToAReportingPumpAndAnOptionalStatus) {
  const Config c = tank::config::parse_config("{}");
  EXPECT_TRUE(c.plant.pump_reports_flow);
  EXPECT_DOUBLE_EQ(c.sim.flow_noise_m3_s, 0.0);
  EXPECT_EQ(c.driver.socketcan.pump_status, tank::control::PumpStatusMode::optional);
}

TEST(ParseConfig, AcceptsBoundsOfClosedRanges) {
  const Config c = tank::config::parse_config(
      R"({"model": {"delay_s": 60, "outlet_area_m2": 0}, "sim": {"step_s": 0.1, "sensor_noise_m": 1}})");
  EXPECT_DOUBLE_EQ(c.model.delay_s, 60.0);
  EXPECT_DOUBLE_EQ(c.model.tank.outlet_area_m2, 0.0);
  EXPECT_DOUBLE_EQ(c.sim.step_s, 0.1);
  EXPECT_DOUBLE_EQ(c.sim.sensor_noise_m, 1.0);
}

std::vector<fs::path> shipped_scenarios() {
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(kSourceDir / "config" / "scenarios")) {
    if (entry.is_regular_file() && entry.path().extension() == ".json") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(ShippedScenarios, EveryFileLoadsWithTheShippedConfig) {
  const auto files = shipped_scenarios();
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    tank::config::Run run;
    try {
      run = tank::config::load_run(kSourceDir / "config" / "tankd.json", file);
    } catch (const ConfigError& e) {
      ADD_FAILURE() << e.what();
      continue;
    }
    EXPECT_EQ(run.scenario.name, file.stem().string());
    EXPECT_GT(run.scenario.duration_s, 0.0);
    for (const FaultSpec& f : run.scenario.faults) {
      EXPECT_LT(f.start_s, f.end_s);
      // A fault ends within the run, or never (loe30-leak-persistent's last to the end).
      if (std::isfinite(f.end_s)) {
        EXPECT_LE(f.end_s, run.scenario.duration_s);
      }
      EXPECT_EQ(std::isinf(f.end_s), file.stem() == "loe30-leak-persistent") << "only the persistent scenario";
    }
  }
}

TEST(ShippedScenarios, TransportDelayScenarioSetsInputDelayThroughOverrides) {
  const auto run = tank::config::load_run(kSourceDir / "config" / "tankd.json",
                                          kSourceDir / "config" / "scenarios" / "loe30-leak-transport1s.json");
  EXPECT_EQ(run.scenario.name, "loe30-leak-transport1s");
  EXPECT_DOUBLE_EQ(run.config.sim.input_delay_s, 1.0);
  // Only the overridden key changes.
  EXPECT_DOUBLE_EQ(run.config.model.delay_s, 2.0);
  EXPECT_DOUBLE_EQ(run.config.sim.step_s, 1.0e-3);
  EXPECT_DOUBLE_EQ(run.config.control.setpoint_m, 0.4);
  ASSERT_EQ(run.scenario.faults.size(), 2U);
  EXPECT_EQ(run.scenario.faults[0].type, FaultType::loss_of_effectiveness);
  EXPECT_DOUBLE_EQ(run.scenario.faults[0].alpha, 0.7);
  EXPECT_EQ(run.scenario.faults[1].type, FaultType::leak);
  EXPECT_DOUBLE_EQ(run.scenario.faults[1].area_m2, 1.0e-5);
}

TEST(ShippedScenarios, OthersLeaveInputDelayAtZero) {
  const auto run = tank::config::load_run(kSourceDir / "config" / "tankd.json",
                                          kSourceDir / "config" / "scenarios" / "loe30-leak.json");
  EXPECT_DOUBLE_EQ(run.config.sim.input_delay_s, 0.0);
}

TEST(LoadRun, WithoutScenarioNamesItNone) {
  const auto run = tank::config::load_run(kSourceDir / "config" / "tankd.json", std::nullopt);
  EXPECT_EQ(run.scenario.name, "none");
  EXPECT_TRUE(run.scenario.faults.empty());
  expect_documented_defaults(run.config);
}

TEST(LoadRun, UnnamedScenarioTakesTheFileStem) {
  const fs::path file = fs::path(testing::TempDir()) / "unnamed-scenario-test.json";
  {
    std::ofstream out(file);
    out << R"({"duration_s": 10})";
  }
  const auto run = tank::config::load_run(kSourceDir / "config" / "tankd.json", file);
  fs::remove(file);
  EXPECT_EQ(run.scenario.name, "unnamed-scenario-test");
  EXPECT_DOUBLE_EQ(run.scenario.duration_s, 10.0);
}

TEST(ParseFault, ReadsEveryFieldOfAValidFault) {
  const FaultSpec f = tank::config::parse_fault(
      R"({"type": "additive", "name": "pump bias", "amplitude_m3_s": 2e-5, "period_s": 10,
          "start_s": 60, "end_s": 100})");
  EXPECT_EQ(f.type, FaultType::additive);
  EXPECT_DOUBLE_EQ(f.amplitude_m3_s, 2.0e-5);
  EXPECT_DOUBLE_EQ(f.period_s, 10.0);
  EXPECT_DOUBLE_EQ(f.start_s, 60.0);
  EXPECT_DOUBLE_EQ(f.end_s, 100.0);
  EXPECT_FALSE(f.active_at(59.999));
  EXPECT_TRUE(f.active_at(60.0));
  EXPECT_TRUE(f.active_at(99.999));
  EXPECT_FALSE(f.active_at(100.0));
  EXPECT_STREQ(tank::config::to_string(f.type), "additive");
}

TEST(ParseFault, OmittedWindowMeansActiveForever) {
  const FaultSpec f = tank::config::parse_fault(R"({"type": "leak", "area_m2": 1e-5})");
  EXPECT_EQ(f.type, FaultType::leak);
  EXPECT_DOUBLE_EQ(f.area_m2, 1.0e-5);
  EXPECT_DOUBLE_EQ(f.start_s, 0.0);
  EXPECT_TRUE(std::isinf(f.end_s));
  EXPECT_TRUE(f.active_at(1.0e9));
}

TEST(ParseFault, NamesProblemsWithTheGivenPath) {
  const auto problems = problems_of(
      [] { (void)tank::config::parse_fault(R"({"type": "loss_of_effectiveness", "alpha": 2})", "faults[3]"); });
  EXPECT_THAT(problems, testing::ElementsAre("faults[3].alpha must be in (0, 1], got 2"));
}

TEST(ParseFault, SyntaxErrorNamesThePath) {
  const auto problems = problems_of([] { (void)tank::config::parse_fault("{\"type\": }", "fault"); });
  ASSERT_EQ(problems.size(), 1U);
  EXPECT_THAT(problems[0], AllOf(StartsWith("fault: invalid JSON: "), HasSubstr("line 1")));
}

TEST(LoadConfig, MissingFileGivesConfigErrorNamingThePath) {
  const fs::path missing = kSourceDir / "config" / "no-such-config.json";
  const auto problems = problems_of([&] { (void)tank::config::load_config(missing); });
  ASSERT_EQ(problems.size(), 1U);
  EXPECT_THAT(problems[0], AllOf(StartsWith(missing.string() + ": "), HasSubstr("cannot open")));
}

TEST(LoadRun, MissingScenarioFileGivesConfigErrorNamingThePath) {
  const fs::path missing = kSourceDir / "config" / "scenarios" / "no-such-scenario.json";
  const auto problems =
      problems_of([&] { (void)tank::config::load_run(kSourceDir / "config" / "tankd.json", missing); });
  ASSERT_EQ(problems.size(), 1U);
  EXPECT_THAT(problems[0], AllOf(StartsWith(missing.string() + ": "), HasSubstr("cannot open")));
}

}  // namespace

// monitor.listen and tank-monitor --listen: numeric addresses only, bound as written.
TEST(ListenAddress, NumericIpv4AndBracketedIpv6WithAPort) {
  const auto v4 = tank::config::parse_listen_address("127.0.0.1:9478");
  ASSERT_TRUE(v4);
  EXPECT_EQ(v4->host, "127.0.0.1");
  EXPECT_EQ(v4->port, 9478);
  EXPECT_FALSE(v4->ipv6);
  const auto v6 = tank::config::parse_listen_address("[::1]:0");
  ASSERT_TRUE(v6);
  EXPECT_EQ(v6->host, "::1");
  EXPECT_EQ(v6->port, 0);
  EXPECT_TRUE(v6->ipv6);
  EXPECT_TRUE(tank::config::parse_listen_address("0.0.0.0:65535"));
  for (const char* bad : {"localhost:9478", "127.0.0.1", "127.0.0.1:", "127.0.0.1:65536", "127.0.0.1:-1",
                          "127.0.0.1:94a", "::1:9478", "[::1]9478", "[::1]:", "[127.0.0.1]:80", "1.2.3:80", ""}) {
    EXPECT_FALSE(tank::config::parse_listen_address(bad)) << bad;
  }
}
