// experiment_start and experiment_abort on the control socket: an experiment
// is judged against the running configuration and the driver before anything
// starts, every problem named with its key path; a good one reaches the
// daemon's start hook exactly as read.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command_fixture.hpp"
#include "tank/config/fault_table.hpp"
#include "tank/experiment/fault_emulation.hpp"

namespace tank::daemon::command_test {
namespace {

using nlohmann::json;
using testing::AllOf;
using testing::ElementsAre;
using testing::HasSubstr;
using testing::StartsWith;

// A context whose start hook records what it was given.
struct Recorder {
  std::vector<config::LiveExperiment> started;
  int aborts{0};
  std::optional<std::string> running;

  CommandContext context(const Config& c, bool sim_driver) {
    CommandContext ctx;
    ctx.config = &c;
    ctx.sim_driver = sim_driver;
    ctx.start_experiment = [this](const config::LiveExperiment& e, const std::string&) {
      started.push_back(e);
      CommandResult r;
      r.response = R"({"ok":true,"cmd":"experiment_start","run":1})";
      return r;
    };
    ctx.abort_experiment = [this] {
      ++aborts;
      CommandResult r;
      r.response = R"({"ok":true,"cmd":"experiment_abort"})";
      return r;
    };
    ctx.running_experiment = [this] { return running; };
    return ctx;
  }
};

std::string start_request(const std::string& experiment) {
  return json{{"cmd", "experiment_start"}, {"experiment", json::parse(experiment)}, {"origin", "e.json"}}.dump();
}

std::vector<std::string> problems(const CommandResult& r) {
  const json j = json::parse(r.response);
  EXPECT_FALSE(j["ok"].get<bool>());
  std::vector<std::string> out;
  if (j.contains("problems")) {
    for (const auto& p : j["problems"]) out.push_back(p.get<std::string>());
  }
  return out;
}

constexpr const char* kLoeAndLeak = R"({"duration_s": 60, "faults": [
  {"type": "loss_of_effectiveness", "alpha": 0.7, "start_s": 10, "end_s": 40},
  {"type": "leak", "area_m2": 5e-6, "start_s": 20, "end_s": 30}]})";

TEST(ExperimentStart, OnARigWithoutEmulationAllowedEveryFaultIsRefusedNamingTheKeyAndTheSetting) {
  Recorder rec;
  const CommandResult r = handle_command(start_request(kLoeAndLeak), rec.context(socketcan_config(), false));
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.rt.has_value());
  EXPECT_THAT(problems(r),
              ElementsAre(AllOf(StartsWith("faults[0].type: loss_of_effectiveness"),
                                HasSubstr("experiment.allow_fault_emulation = true")),
                          AllOf(StartsWith("faults[1].type: tankd cannot emulate leak on driver socketcan"),
                                HasSubstr("leak-valve actuator"))));
  EXPECT_TRUE(rec.started.empty()) << "nothing starts";
}

TEST(ExperimentStart, WithEmulationAllowedOnlyTheFaultsSoftwareCannotEmulateAreRefused) {
  Config c = socketcan_config();
  c.experiment.allow_fault_emulation = true;
  Recorder rec;
  const CommandResult r = handle_command(start_request(kLoeAndLeak), rec.context(c, false));
  EXPECT_THAT(problems(r), ElementsAre(StartsWith("faults[1].type: tankd cannot emulate leak")));
  EXPECT_TRUE(rec.started.empty());
  // Every fault type software cannot emulate (a leak, the sensor's and the pump's own faults).
  int refused = 0;
  for (std::size_t i = 0; i < config::kFaultTypeCount; ++i) {
    const auto t = static_cast<config::FaultType>(i);
    if (experiment::emulable(t)) continue;
    const std::string type = config::to_string(t);
    SCOPED_TRACE(type);
    // A valid fault of the type: each parameter its table row lists, at a value in its range.
    json f{{"type", type}, {"start_s", 1}};
    for (const auto& param : config::fault_info(t).params) {
      for (const double v : {0.5, 1e-5, 1e-2, 1.0}) {
        if (param.range.contains(v)) {
          f[std::string(param.key)] = v;
          break;
        }
      }
    }
    const std::string e = json{{"duration_s", 60}, {"faults", json::array({f})}}.dump();
    EXPECT_THAT(problems(handle_command(start_request(e), rec.context(c, false))),
                ElementsAre(StartsWith("faults[0].type: tankd cannot emulate " + type)));
    ++refused;
  }
  EXPECT_EQ(refused, static_cast<int>(config::kFaultTypeCount) - 5);
  EXPECT_TRUE(rec.started.empty());
}

TEST(ExperimentStart, EmulableFaultsOnAnAllowedRigReachTheStartHookAsRead) {
  Config c = socketcan_config();
  c.experiment.allow_fault_emulation = true;
  Recorder rec;
  const CommandResult r = handle_command(start_request(R"({"duration_s": 60,
      "setpoint": [{"at_s": 0, "m": 0.3}, {"at_s": 20, "m": 0.4, "ramp_s": 5}],
      "mode": [{"at_s": 10, "law": "ftc"}],
      "faults": [{"type": "loss_of_effectiveness", "alpha": 0.7, "start_s": 10, "end_s": 40},
                 {"type": "additive", "amplitude_m3_s": 1e-5, "period_s": 20, "start_s": 5},
                 {"type": "sensor_bias", "offset_m": 0.01, "start_s": 30, "end_s": 35},
                 {"type": "sensor_drift", "rate_m_s": 1e-4, "start_s": 40, "end_s": 50}]})"),
                                         rec.context(c, false));
  EXPECT_TRUE(r.ok) << r.response;
  ASSERT_EQ(rec.started.size(), 1U);
  const config::LiveExperiment& e = rec.started[0];
  EXPECT_EQ(e.scenario.name, "e.json") << "no name: its origin";
  EXPECT_DOUBLE_EQ(e.scenario.duration_s, 60.0);
  ASSERT_EQ(e.experiment.setpoint_count, 2U);
  EXPECT_DOUBLE_EQ(e.experiment.setpoint[1].ramp_s, 5.0);
  ASSERT_EQ(e.experiment.mode_count, 1U);
  EXPECT_EQ(e.experiment.mode[0].law, control::ControlMode::ftc);
  ASSERT_EQ(e.scenario.faults.size(), 4U);
  EXPECT_DOUBLE_EQ(e.scenario.faults[0].alpha, 0.7);
}

TEST(ExperimentStart, OnTheSimDriverEveryPlantFaultIsPlayedWithoutEmulation) {
  Recorder rec;
  const CommandResult r = handle_command(start_request(kLoeAndLeak), rec.context(default_config(), true));
  EXPECT_TRUE(r.ok) << r.response;
  EXPECT_EQ(rec.started.size(), 1U);
}

TEST(ExperimentStart, OverridesAreRefusedNamingThemAndTankSim) {
  Recorder rec;
  const CommandResult r = handle_command(
      start_request(R"({"duration_s": 60, "overrides": {"sim": {"input_delay_s": 2}}})"), rec.context(default_config(), true));
  EXPECT_THAT(problems(r), ElementsAre(AllOf(StartsWith("overrides must be empty for tankd"), HasSubstr("tank-sim"))));
  EXPECT_TRUE(rec.started.empty());
}

TEST(ExperimentStart, ASetpointOutsideTheRunningLimitsIsRefusedNamingItsEntry) {
  Config c = default_config();
  c.commands.setpoint_max_m = 0.45;
  Recorder rec;
  const CommandResult r =
      handle_command(start_request(R"({"duration_s": 60, "setpoint": [{"at_s": 0, "m": 0.5}]})"), rec.context(c, true));
  EXPECT_THAT(problems(r), ElementsAre(StartsWith("setpoint[0].m must be in [control.setpoint_min_m, "
                                                  "control.setpoint_max_m] = [0.05, 0.45], got 0.5")));
  EXPECT_THAT(json::parse(r.response)["error"].get<std::string>(), StartsWith("experiment rejected: setpoint[0].m"));
}

TEST(ExperimentStart, TheRequestItselfIsChecked) {
  Recorder rec;
  const CommandContext ctx = rec.context(default_config(), true);
  EXPECT_EQ(handle_command(R"({"cmd":"experiment_start"})", ctx).response,
            err("experiment is required (an experiment file's object)"));
  EXPECT_THAT(handle_command(R"({"cmd":"experiment_start","experiment":{"duration_s":1},"orgin":"x"})", ctx).response,
              HasSubstr("orgin is not a known key"));
  EXPECT_TRUE(rec.started.empty());
}

TEST(ExperimentStart, SetpointAndModeAreRefusedWhileAnExperimentRunsNamingIt) {
  Recorder rec;
  rec.running = "staircase";
  const CommandContext ctx = rec.context(default_config(), true);
  for (const char* line : {R"({"cmd":"set_setpoint","value":0.3})", R"({"cmd":"set_mode","value":"ftc"})"}) {
    SCOPED_TRACE(line);
    const CommandResult r = handle_command(line, ctx);
    EXPECT_FALSE(r.ok);
    EXPECT_FALSE(r.rt.has_value());
    EXPECT_THAT(r.response, AllOf(HasSubstr("while the experiment \\\"staircase\\\" runs"),
                                  HasSubstr("tankctl experiment abort")));
  }
  rec.running.reset();
  EXPECT_TRUE(handle_command(R"({"cmd":"set_setpoint","value":0.3})", ctx).ok);
}

TEST(ExperimentAbort, GoesToTheDaemonsAbortHook) {
  Recorder rec;
  const CommandResult r = handle_command(R"({"cmd":"experiment_abort"})", rec.context(default_config(), true));
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(rec.aborts, 1);
}

}  // namespace
}  // namespace tank::daemon::command_test
