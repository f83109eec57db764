// Validation of tankd's config (config/tankd.json) and scenario files
// (config/scenarios/*.json): every malformed document is rejected with a
// ConfigError whose problems name the key path and the value found, all of
// them at once; the shipped files load with the documented values.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <ostream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tank/config/config.hpp"
#include "tank/config/fault_table.hpp"
#include "tank/control/control_mode.hpp"

namespace {

namespace fs = std::filesystem;
using tank::config::Config;
using tank::config::ConfigError;
using tank::config::FaultSpec;
using tank::config::FaultType;
using testing::AllOf;
using testing::HasSubstr;
using testing::Matcher;
using testing::StartsWith;

const fs::path kSourceDir{TANK_SOURCE_DIR};

// "a, b, c": the names a "must be one of" problem lists, from their table.
template <typename Rows>
std::string one_of(const Rows& rows) {
  std::string s;
  for (const auto& r : rows) {
    if (!s.empty()) s += ", ";
    if constexpr (std::is_convertible_v<decltype(r), std::string_view>) {
      s += r;
    } else {
      s += r.name;
    }
  }
  return s;
}
const std::string kModes = one_of(tank::control::kControlModeNames);
const std::string kFaultTypes = one_of(tank::config::fault_types());
const std::string kBusFaultTypes = one_of(tank::config::bus_fault_types());

// The shipped config/tankd.json, inline so that scenario cases do not depend
// on the file.
constexpr const char* kValidConfig = R"({
  "model": {
    "tank_area_m2": 0.0154,
    "outlet_area_m2": 2.0e-5,
    "inlet_gain_coeffs": [0.68, -0.6614, 0.7857],
    "gravity_m_s2": 9.81,
    "delay_s": 2.0
  },
  "control": {
    "mode": "ftc",
    "setpoint_m": 0.4,
    "gain_k": 0.2,
    "gamma_gain": 1.0,
    "pump_max_m3_s": 2.0e-4
  },
  "sim": {
    "x0_m": 0.0,
    "input_delay_s": 0.0,
    "sensor_noise_m": 0.0,
    "seed": 1,
    "step_s": 0.001
  }
})";

// The problems of the ConfigError `f` throws; a test failure if it throws none.
// Any other exception escapes and fails the test with its message.
template <typename F>
std::vector<std::string> problems_of(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.problems();
  }
  ADD_FAILURE() << "expected a ConfigError, but the document was accepted";
  return {};
}

// One malformed document and the problems it must produce: each matcher
// matches exactly one problem and no problem is left over. Most are exact
// strings; syntax errors come from nlohmann and are matched by their parts.
struct BadDocument {
  const char* name;
  const char* text;
  std::vector<Matcher<const std::string&>> problems;

  friend void PrintTo(const BadDocument& d, std::ostream* os) { *os << d.name << ": " << d.text; }
};

std::string case_name(const testing::TestParamInfo<BadDocument>& info) { return info.param.name; }

// ---------------------------------------------------------------------------
// Malformed config documents, through parse_config(text, "tankd.json").

class MalformedConfig : public testing::TestWithParam<BadDocument> {};

TEST_P(MalformedConfig, IsRejectedWithEveryProblemNamed) {
  const BadDocument& doc = GetParam();
  const auto problems = problems_of([&] { (void)tank::config::parse_config(doc.text, "tankd.json"); });
  EXPECT_THAT(problems, testing::UnorderedElementsAreArray(doc.problems));
}

const BadDocument kMalformedConfigs[] = {
    // Values out of range.
    {"NegativeTankArea", R"({"model": {"tank_area_m2": -1}})", {"model.tank_area_m2 must be > 0, got -1"}},
    {"ZeroTankArea", R"({"model": {"tank_area_m2": 0}})", {"model.tank_area_m2 must be > 0, got 0"}},
    {"NegativeOutletArea",
     R"({"model": {"outlet_area_m2": -2e-5}})",
     {"model.outlet_area_m2 must be >= 0, got -2e-05"}},
    {"ZeroGravity", R"({"model": {"gravity_m_s2": 0.0}})", {"model.gravity_m_s2 must be > 0, got 0.0"}},
    {"NegativeDelay", R"({"model": {"delay_s": -0.5}})", {"model.delay_s must be in [0, 60], got -0.5"}},
    {"DelayAboveSixtySeconds", R"({"model": {"delay_s": 61}})", {"model.delay_s must be in [0, 60], got 61"}},
    {"InputDelayAboveSixtySeconds",
     R"({"sim": {"input_delay_s": 120}})",
     {"sim.input_delay_s must be in [0, 60], got 120"}},
    {"SetpointAboveCheckedRange",
     R"({"control": {"setpoint_m": 2.5}})",
     {"control.setpoint_m must be in [0, 2], got 2.5"}},
    {"NegativeSetpoint", R"({"control": {"setpoint_m": -0.1}})", {"control.setpoint_m must be in [0, 2], got -0.1"}},
    {"ZeroGainK", R"({"control": {"gain_k": 0}})", {"control.gain_k must be > 0, got 0"}},
    {"NegativeGammaGain", R"({"control": {"gamma_gain": -1}})", {"control.gamma_gain must be >= 0, got -1"}},
    {"ZeroPumpMax", R"({"control": {"pump_max_m3_s": 0}})", {"control.pump_max_m3_s must be > 0, got 0"}},
    {"NegativeInitialLevel", R"({"sim": {"x0_m": -0.01}})", {"sim.x0_m must be in [0, 2], got -0.01"}},
    {"NegativeSensorNoise",
     R"({"sim": {"sensor_noise_m": -0.01}})",
     {"sim.sensor_noise_m must be in [0, 1], got -0.01"}},
    {"ZeroStep", R"({"sim": {"step_s": 0}})", {"sim.step_s must be in (0, 0.1], got 0"}},
    {"StepAboveTenthOfASecond", R"({"sim": {"step_s": 0.2}})", {"sim.step_s must be in (0, 0.1], got 0.2"}},
    {"NegativeSeed", R"({"sim": {"seed": -1}})", {"sim.seed must be an integer >= 0, got -1"}},
    {"FractionalSeed", R"({"sim": {"seed": 1.5}})", {"sim.seed must be an integer >= 0, got 1.5"}},
    {"SeedWrittenAsFloat", R"({"sim": {"seed": 1.0}})", {"sim.seed must be an integer >= 0, got 1.0"}},
    {"DelayTooLongForStep",
     R"({"model": {"delay_s": 60}, "sim": {"step_s": 1e-6}})",
     {"model.delay_s / sim.step_s must be <= 1e7 (history length), got 60000000.0"}},
    {"InputDelayTooLongForStep",
     R"({"model": {"delay_s": 0}, "sim": {"input_delay_s": 20, "step_s": 1e-6}})",
     {"sim.input_delay_s / sim.step_s must be <= 1e7 (history length), got 20000000.0"}},

    // Wrong types.
    {"TankAreaAsString",
     R"({"model": {"tank_area_m2": "0.0154"}})",
     {R"(model.tank_area_m2 must be a number, got "0.0154")"}},
    {"GainKAsBoolean", R"({"control": {"gain_k": true}})", {"control.gain_k must be a number, got true"}},
    {"StepAsNull", R"({"sim": {"step_s": null}})", {"sim.step_s must be a number, got null"}},
    {"SeedAsString", R"({"sim": {"seed": "1"}})", {R"(sim.seed must be an integer >= 0, got "1")"}},

    // Enumerations.
    {"UnknownControlMode",
     R"({"control": {"mode": "pid"}})",
     {"control.mode must be one of " + kModes + R"(, got "pid")"}},
    {"ControlModeIsCaseSensitive",
     R"({"control": {"mode": "FTC"}})",
     {"control.mode must be one of " + kModes + R"(, got "FTC")"}},
    {"ControlModeAsNumber", R"({"control": {"mode": 1}})", {"control.mode must be one of " + kModes + ", got 1"}},

    // inlet_gain_coeffs.
    {"TwoInletGainCoeffs",
     R"({"model": {"inlet_gain_coeffs": [0.68, -0.6614]}})",
     {"model.inlet_gain_coeffs must be an array of 3 numbers [c0, c1, c2], got an array of 2 elements"}},
    {"FourInletGainCoeffs",
     R"({"model": {"inlet_gain_coeffs": [0.68, -0.6614, 0.7857, 0.1]}})",
     {"model.inlet_gain_coeffs must be an array of 3 numbers [c0, c1, c2], got an array of 4 elements"}},
    {"InletGainCoeffsAsNumber",
     R"({"model": {"inlet_gain_coeffs": 0.68}})",
     {"model.inlet_gain_coeffs must be an array of 3 numbers [c0, c1, c2], got 0.68"}},
    {"InletGainCoeffStringElement",
     R"({"model": {"inlet_gain_coeffs": [0.68, "-0.6614", 0.7857]}})",
     {R"(model.inlet_gain_coeffs[1] must be a finite number, got "-0.6614")"}},
    {"InletGainCoeffsEveryBadElement",
     R"({"model": {"inlet_gain_coeffs": [null, 0.5, [1]]}})",
     {"model.inlet_gain_coeffs[0] must be a finite number, got null",
      "model.inlet_gain_coeffs[2] must be a finite number, got an array"}},
    {"InletGainZeroOnEmptyTank",
     R"({"model": {"inlet_gain_coeffs": [-1, 0, 0]}})",
     {"model.inlet_gain_coeffs give 1 + A(x) = 0 <= 0 at x = 0 m; g(xd) must stay > 0 on [0, 2] m"}},
    {"InletGainNegativeAtOneMetre",
     R"({"model": {"inlet_gain_coeffs": [0, -1, 0]}})",
     {"model.inlet_gain_coeffs give 1 + A(x) = 0 <= 0 at x = 1 m; g(xd) must stay > 0 on [0, 2] m"}},
    {"InletGainNegativeNearTopOfRange",
     R"({"model": {"inlet_gain_coeffs": [0, 0, -0.3]}})",
     {"model.inlet_gain_coeffs give 1 + A(x) = -0.00467 <= 0 at x = 1.83 m; g(xd) must stay > 0 on [0, 2] m"}},
    // 1 + A(x) = 1e5 (x - 0.005)^2 - 1: positive at every 1 cm grid point, -1 at 5 mm.
    {"InletGainDipBetweenGridPoints",
     R"({"model": {"inlet_gain_coeffs": [0.5, -1000, 100000]}})",
     {"model.inlet_gain_coeffs give 1 + A(x) = -1 <= 0 at x = 0.005 m; g(xd) must stay > 0 on [0, 2] m"}},

    // Unknown keys.
    {"UnknownTopLevelKey",
     R"({"modle": {"tank_area_m2": 0.0154}})",
     {"modle is not a known key (did you mean model?)"}},
    {"MisspelledSetpoint",
     R"({"control": {"setpont_m": 0.4}})",
     {"control.setpont_m is not a known key (did you mean setpoint_m?)"}},
    {"UnknownModelKey",
     R"({"model": {"delay": 2.0}})",
     {"model.delay is not a known key (did you mean delay_s?)"}},
    // Keys that do not look like keys are quoted, so that each problem stays one line (found by fuzz_config).
    {"EmptyKeyIsQuoted",
     R"({"": 1})",
     {R"("" is not a known key (known here: $schema, control, driver, loop, model, monitor, plant, safety, sim, telemetry))"}},
    {"KeyWithNewlineIsEscaped",
     R"({"model": {"a\nb": 1}})",
     {R"(model."a\nb" is not a known key (known here: delay_s, gravity_m_s2, inlet_gain_coeffs, outlet_area_m2, tank_area_m2))"}},

    // Structure.
    {"TopLevelArray", R"([{"model": {}}])", {"tankd.json: the document must be an object, got an array"}},
    {"TopLevelNumber", "42", {"tankd.json: the document must be an object, got 42"}},
    {"ModelSectionAsNumber", R"({"model": 5})", {"model must be an object, got 5"}},
    {"SimSectionAsArray", R"({"sim": [0.001]})", {"sim must be an object, got an array"}},
    {"ControlSectionAsNull", R"({"control": null})", {"control must be an object, got null"}},

    // Syntax.
    {"MissingComma",
     "{\n  \"model\": {\n    \"tank_area_m2\": 0.0154\n    \"delay_s\": 2.0\n  }\n}",
     {AllOf(StartsWith("tankd.json: invalid JSON: "), HasSubstr("line 4"))}},
    {"TrailingComma",
     "{\"sim\": {\"seed\": 1,}}",
     {AllOf(StartsWith("tankd.json: invalid JSON: "), HasSubstr("line 1"))}},
    {"EmptyText",
     "",
     {AllOf(StartsWith("tankd.json: invalid JSON: "), HasSubstr("line 1"), HasSubstr("end of input"))}},
    {"Truncated",
     "{\"model\": {\"tank_area_m2\": 0.0154",
     {AllOf(StartsWith("tankd.json: invalid JSON: "), HasSubstr("line 1"))}},
    {"NumberTooLargeForDouble",
     R"({"model": {"tank_area_m2": 1e400}})",
     {"tankd.json: invalid JSON: number overflow parsing '1e400'"}},
    {"DuplicateSection",
     R"({"model": {"delay_s": 2}, "model": {"delay_s": 3}})",
     {R"(tankd.json: duplicate key "model")"}},
    {"DuplicateNestedKey",
     R"({"model": {"tank_area_m2": 0.0154, "delay_s": 2, "tank_area_m2": 0.02}})",
     {R"(tankd.json: duplicate key "model.tank_area_m2")"}},

    // Everything at once: every problem is reported, not just the first.
    {"SeveralErrorsAllReported",
     R"({
       "model": {"tank_area_m2": -1, "inlet_gain_coeffs": [1, 2], "delay_s": "2"},
       "control": {"mode": "auto", "setpont_m": 0.4, "gain_k": 0},
       "sim": {"seed": -3, "step_s": 0.5},
       "extra": true
     })",
     {"model.tank_area_m2 must be > 0, got -1",
      "model.inlet_gain_coeffs must be an array of 3 numbers [c0, c1, c2], got an array of 2 elements",
      R"(model.delay_s must be a number, got "2")", "control.mode must be one of " + kModes + R"(, got "auto")",
      "control.gain_k must be > 0, got 0",
      "control.setpont_m is not a known key (did you mean setpoint_m?)",
      "sim.seed must be an integer >= 0, got -3", "sim.step_s must be in (0, 0.1], got 0.5",
      "extra is not a known key (known here: $schema, control, driver, loop, model, monitor, plant, safety, sim, telemetry)"}},
    // The daemon's sections (loop, safety, driver, telemetry, command socket).
    {"LoopPeriodTooShort", R"({"loop": {"period_ms": 0.5}})", {"loop.period_ms must be in [1, 1000], got 0.5"}},
    {"LoopPriorityOutOfRange", R"({"loop": {"rt_priority": 120}})", {"loop.rt_priority must be in [1, 99], got 120"}},
    {"LoopPriorityNotInteger", R"({"loop": {"rt_priority": 50.5}})",
     {"loop.rt_priority must be an integer, got 50.5"}},
    {"LoopCpuNegative", R"({"loop": {"cpu": -2}})", {"loop.cpu must be in [-1, 1023], got -2"}},
    {"LoopLockMemoryNotBool", R"({"loop": {"lock_memory": "yes"}})",
     {R"(loop.lock_memory must be true or false, got "yes")"}},
    {"SafetyHighHighBelowSetpointMax", R"({"safety": {"level_high_high_m": 0.5}})",
     {"safety.level_high_high_m must be > control.setpoint_max_m (0.55), got 0.5"}},
    {"SafetyTimeoutShorterThanThePeriod", R"({"safety": {"sensor_timeout_ms": 5}})",
     {"safety.sensor_timeout_ms must be >= loop.period_ms (10.0), got 5.0"}},
    {"SafetyRecoverySamplesZero", R"({"safety": {"recovery_samples": 0}})",
     {"safety.recovery_samples must be in [1, 100000], got 0"}},
    {"DriverTypeUnknown", R"({"driver": {"type": "modbus"}})",
     {R"(driver.type must be one of sim, socketcan, got "modbus")"}},
    {"TelemetryRateAboveTheLoopRate", R"({"telemetry": {"rate_hz": 500}})",
     {"telemetry.rate_hz must be <= the loop rate 1000/loop.period_ms (100.0 Hz), got 500.0"}},
    {"TelemetryBufferTooSmall", R"({"telemetry": {"client_buffer_bytes": 100}})",
     {"telemetry.client_buffer_bytes must be in [4096, 67108864], got 100"}},
    {"TelemetrySocketNotAString", R"({"telemetry": {"socket": 5}})", {"telemetry.socket must be a string, got 5"}},
    {"SetpointLimitsReversed", R"({"control": {"setpoint_min_m": 0.5, "setpoint_max_m": 0.3}})",
     {"control.setpoint_min_m must be < control.setpoint_max_m (0.3), got 0.5"}},
    {"SetpointOutsideItsLimits", R"({"control": {"setpoint_m": 0.6}})",
     {"control.setpoint_m must be in [control.setpoint_min_m, control.setpoint_max_m] = [0.05, 0.55], got 0.6"}},
    {"AllowedUidsNotAnArray", R"({"control": {"allowed_uids": 0}})",
     {"control.allowed_uids must be an array of numeric ids, got 0"}},
    {"AllowedGidsWithANegativeId", R"({"control": {"allowed_gids": [100, -1]}})",
     {"control.allowed_gids[1] must be an id in [0, 4294967294], got -1"}},
    {"SimScenarioNotAString", R"({"sim": {"scenario": ["a.json"]}})",
     {"sim.scenario must be a string, got an array"}},
    {"ModeBlendNegative", R"({"control": {"mode_blend_s": -1}})", {"control.mode_blend_s must be in [0, 60], got -1"}},
    {"CanIdAboveElevenBits", R"({"driver": {"socketcan": {"level_sensor_id": 2048}}})",
     {"driver.socketcan.level_sensor_id must be in [0, 2047], got 2048"}},
    {"CanIdsNotDistinct", R"({"driver": {"socketcan": {"pump_command_id": 272}}})",
     {"driver.socketcan: level_sensor_id, pump_command_id and pump_status_id must differ"}},
    {"CanInterfaceTooLong", R"({"driver": {"socketcan": {"interface": "a_very_long_ifname0"}}})",
     {R"(driver.socketcan.interface must be an interface name of 1..15 characters, got "a_very_long_ifname0")"}},
    {"RxBoundBelowWhatTheBusCarries", R"({"driver": {"socketcan": {"max_rx_per_cycle": 20}}})",
     {"driver.socketcan.max_rx_per_cycle must be 0 (derived: 91) or >= 46, the 8-byte frames a 500000 bit/s bus "
      "(driver.socketcan.bitrate_bps) carries in one loop.period_ms (10.0 ms), got 20"}},
    {"RxBoundFollowsPeriodAndBitrate",
     R"({"loop": {"period_ms": 1}, "telemetry": {"rate_hz": 100},
         "driver": {"socketcan": {"bitrate_bps": 1000000, "max_rx_per_cycle": 9}}})",
     {"driver.socketcan.max_rx_per_cycle must be 0 (derived: 19) or >= 10, the 8-byte frames a 1000000 bit/s bus "
      "(driver.socketcan.bitrate_bps) carries in one loop.period_ms (1.0 ms), got 9"}},
    {"RxBoundAboveItsLimit", R"({"driver": {"socketcan": {"max_rx_per_cycle": 70000}}})",
     {"driver.socketcan.max_rx_per_cycle must be in [0, 65535], got 70000"}},
    {"BitrateAboveClassicCan", R"({"driver": {"socketcan": {"bitrate_bps": 2000000}}})",
     {"driver.socketcan.bitrate_bps must be in [10000, 1000000], got 2000000"}},
    {"BabbleFactorTooSmall", R"({"driver": {"socketcan": {"babble_rate_factor": 1.0}}})",
     {"driver.socketcan.babble_rate_factor must be in [1.5, 1000], got 1.0"}},
    {"BabbleThresholdAboveWhatTheBusCarries",
     R"({"driver": {"socketcan": {"bitrate_bps": 125000}}, "plant": {"sensor_rate_hz": 1000}})",
     {"driver.socketcan.babble_rate_factor x plant.sensor_rate_hz (4000.0 frames/s) must be below the 8-byte frames "
      "a 125000 bit/s bus carries (1126.0 frames/s), or a babbling node could never be told from the sensor, got "
      "babble_rate_factor 4.0"}},
    {"BabbleBoundCyclesZero", R"({"driver": {"socketcan": {"babble_bound_cycles": 0}}})",
     {"driver.socketcan.babble_bound_cycles must be in [1, 1000], got 0"}},
    {"PlantPumpTimeoutTooShort", R"({"plant": {"pump_timeout_ms": 1}})",
     {"plant.pump_timeout_ms must be in [10, 60000], got 1"}},
    // tank-monitor's section.
    {"MonitorListenNotAnAddress", R"({"monitor": {"listen": "localhost:9478"}})",
     {"monitor.listen must be HOST:PORT with a numeric IPv4 address or a bracketed IPv6 one and a port 0-65535 "
      R"((e.g. "127.0.0.1:9478", "[::1]:9478"), got "localhost:9478")"}},
    {"MonitorListenPortTooLarge", R"({"monitor": {"listen": "127.0.0.1:65536"}})",
     {"monitor.listen must be HOST:PORT with a numeric IPv4 address or a bracketed IPv6 one and a port 0-65535 "
      R"((e.g. "127.0.0.1:9478", "[::1]:9478"), got "127.0.0.1:65536")"}},
    {"MonitorListenIpv6WithoutBrackets", R"({"monitor": {"listen": "::1:9478"}})",
     {"monitor.listen must be HOST:PORT with a numeric IPv4 address or a bracketed IPv6 one and a port 0-65535 "
      R"((e.g. "127.0.0.1:9478", "[::1]:9478"), got "::1:9478")"}},
    {"MonitorListenTooShortIsReportedOnce", R"({"monitor": {"listen": ":1"}})",
     {R"(monitor.listen must be an address of 3..64 characters, got ":1")"}},
    {"MonitorEventsTooFast", R"({"monitor": {"events_hz": 100}})", {"monitor.events_hz must be in [0.1, 50], got 100"}},
    {"MonitorNoClients", R"({"monitor": {"max_clients": 0}})", {"monitor.max_clients must be in [1, 256], got 0"}},
    {"MonitorWindowTooShort", R"({"monitor": {"window_s": 1}})", {"monitor.window_s must be in [10, 3600], got 1"}},
    {"MonitorTooFewConnections", R"({"monitor": {"max_connections": 2}})",
     {"monitor.max_connections must be in [8, 16384], got 2"}},
    {"MonitorIdleTimeoutZero", R"({"monitor": {"idle_timeout_s": 0}})",
     {"monitor.idle_timeout_s must be in [1, 600], got 0"}},
    {"MonitorUnknownKey", R"({"monitor": {"port": 9478}})",
     {"monitor.port is not a known key (known here: events_hz, idle_timeout_s, listen, max_clients, max_connections, "
      "window_s)"}},
    {"EverySyntaxProblemOfOneDocumentWithDuplicates",
     R"({"sim": {"seed": 1, "seed": 2}, "control": {"mode": "ftc", "mode": "nominal"}})",
     {R"(tankd.json: duplicate key "sim.seed")", R"(tankd.json: duplicate key "control.mode")"}},
};

INSTANTIATE_TEST_SUITE_P(ConfigDocuments, MalformedConfig, testing::ValuesIn(kMalformedConfigs), case_name);

// ---------------------------------------------------------------------------
// Malformed scenario documents, through parse_run(valid config, "tankd.json",
// text, "s.json").

class MalformedScenario : public testing::TestWithParam<BadDocument> {};

TEST_P(MalformedScenario, IsRejectedWithEveryProblemNamed) {
  const BadDocument& doc = GetParam();
  const auto problems =
      problems_of([&] { (void)tank::config::parse_run(kValidConfig, "tankd.json", doc.text, "s.json"); });
  EXPECT_THAT(problems, testing::UnorderedElementsAreArray(doc.problems));
}

const BadDocument kMalformedScenarios[] = {
    // The scenario itself.
    {"MissingDuration", R"({"name": "x", "faults": []})", {"duration_s is required (a number in (0, 1e+06])"}},
    {"ZeroDuration", R"({"duration_s": 0})", {"duration_s must be in (0, 1e+06], got 0"}},
    {"DurationAsString", R"({"duration_s": "150"})", {R"(duration_s must be a number, got "150")"}},
    {"NameAsNumber", R"({"name": 5, "duration_s": 150})", {"name must be a string, got 5"}},
    {"UnknownScenarioKey",
     R"({"duration_s": 150, "fault": []})",
     {"fault is not a known key (did you mean faults?)"}},
    {"ScenarioNotAnObject", R"([{"duration_s": 150}])", {"s.json: the document must be an object, got an array"}},
    {"ScenarioSyntaxError",
     "{\n  \"duration_s\": 150,\n  \"faults\": [\n    {\"type\": \"leak\" \"area_m2\": 1e-5}\n  ]\n}",
     {AllOf(StartsWith("s.json: invalid JSON: "), HasSubstr("line 4"))}},
    {"ScenarioDuplicateFaultKey",
     R"({"duration_s": 150, "faults": [
          {"type": "leak", "area_m2": 1e-5},
          {"type": "loss_of_effectiveness", "alpha": 0.7, "alpha": 0.8}]})",
     {R"(s.json: duplicate key "faults[1].alpha")"}},

    // faults.
    {"FaultsNotAnArray",
     R"({"duration_s": 150, "faults": {"type": "leak", "area_m2": 1e-5}})",
     {"faults must be an array of fault objects, got an object"}},
    {"FaultNotAnObject", R"({"duration_s": 150, "faults": [42]})", {"faults[0] must be an object, got 42"}},
    {"FaultMissingType",
     R"({"duration_s": 150, "faults": [{"alpha": 0.7, "start_s": 80}]})",
     {"faults[0].type is required (one of " + kFaultTypes + ")"}},
    {"UnknownFaultType",
     R"({"duration_s": 150, "faults": [{"type": "bias", "amplitude_m3_s": 1e-5}]})",
     {"faults[0].type must be one of " + kFaultTypes + R"(, got "bias")"}},
    {"FaultTypeAsNumber",
     R"({"duration_s": 150, "faults": [{"type": 1}]})",
     {"faults[0].type must be one of " + kFaultTypes + ", got 1"}},
    {"AlphaZero",
     R"({"duration_s": 150, "faults": [{"type": "loss_of_effectiveness", "alpha": 0}]})",
     {"faults[0].alpha must be in (0, 1], got 0"}},
    {"AlphaAboveOne",
     R"({"duration_s": 150, "faults": [{"type": "loss_of_effectiveness", "alpha": 1.5}]})",
     {"faults[0].alpha must be in (0, 1], got 1.5"}},
    {"LossOfEffectivenessWithoutAlpha",
     R"({"duration_s": 150, "faults": [{"type": "loss_of_effectiveness", "start_s": 80}]})",
     {"faults[0].alpha is required (a number in (0, 1])"}},
    {"NegativeLeakArea",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": -1e-5}]})",
     {"faults[0].area_m2 must be > 0, got -1e-05"}},
    {"LeakWithoutArea",
     R"({"duration_s": 150, "faults": [{"type": "leak"}]})",
     {"faults[0].area_m2 is required (a number > 0)"}},
    {"AdditiveWithoutAmplitude",
     R"({"duration_s": 150, "faults": [{"type": "additive", "period_s": 10}]})",
     {"faults[0].amplitude_m3_s is required (a number in [-1, 1])"}},
    {"AdditiveZeroPeriod",
     R"({"duration_s": 150, "faults": [{"type": "additive", "amplitude_m3_s": 2e-5, "period_s": 0}]})",
     {"faults[0].period_s must be > 0, got 0"}},
    {"EndEqualToStart",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "start_s": 80, "end_s": 80}]})",
     {"faults[0].end_s must be > start_s (80), got 80"}},
    {"EndBeforeStart",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "start_s": 90, "end_s": 80.5}]})",
     {"faults[0].end_s must be > start_s (90), got 80.5"}},
    {"EndZeroWithDefaultStart",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "end_s": 0}]})",
     {"faults[0].end_s must be > start_s (0 by default), got 0"}},
    {"NegativeStartNotComparedWithEnd",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "start_s": -5, "end_s": 0}]})",
     {"faults[0].start_s must be >= 0, got -5"}},
    {"MisspelledKeyInFault",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "strat_s": 80}]})",
     {"faults[0].strat_s is not a known key (did you mean start_s?)"}},
    {"ParameterOfAnotherFaultType",
     R"({"duration_s": 150, "faults": [{"type": "leak", "area_m2": 1e-5, "alpha": 0.7}]})",
     {"faults[0].alpha is not a known key (known here: area_m2, end_s, name, start_s, type)"}},
    {"SecondFaultNamedByIndex",
     R"({"duration_s": 150, "faults": [
          {"type": "leak", "area_m2": 1e-5},
          {"type": "loss_of_effectiveness", "alpha": -0.2}]})",
     {"faults[1].alpha must be in (0, 1], got -0.2"}},

    // overrides.
    {"OverridesNotAnObject",
     R"({"duration_s": 150, "overrides": [1]})",
     {"overrides must be an object (a partial config), got an array"}},
    {"OverridesValueOutOfRange",
     R"({"duration_s": 150, "overrides": {"sim": {"input_delay_s": 90}}})",
     {"overrides.sim.input_delay_s must be in [0, 60], got 90"}},
    {"OverridesMisspelledKey",
     R"({"duration_s": 150, "overrides": {"sim": {"inputdelay_s": 1}}})",
     {"overrides.sim.inputdelay_s is not a known key (did you mean input_delay_s?)"}},
    {"OverridesSectionNotAnObject",
     R"({"duration_s": 150, "overrides": {"model": 1}})",
     {"overrides.model must be an object, got 1"}},
    {"OverridesUnknownSection",
     R"({"duration_s": 150, "overrides": {"pump": {}}})",
     {"overrides.pump is not a known key (known here: $schema, control, driver, loop, model, monitor, plant, safety, sim, telemetry)"}},
    {"OverridesBreakConsistency",
     R"({"duration_s": 150, "overrides": {"model": {"delay_s": 60}, "sim": {"step_s": 1e-6}}})",
     {"model.delay_s / sim.step_s must be <= 1e7 (history length), got 60000000.0"}},

    // Everything at once.
    {"BusFaultUnknownType", R"({"duration_s": 10, "bus_faults": [{"type": "jam"}]})",
     {"bus_faults[0].type must be one of " + kBusFaultTypes + R"(, got "jam")"}},
    {"BusFaultWithParameter", R"({"duration_s": 10, "bus_faults": [{"type": "drop", "flow_m3_s": 1e-3}]})",
     {"bus_faults[0].flow_m3_s is not a known key (known here: end_s, name, start_s, type)"}},
    {"SeveralErrorsAllReported",
     R"({
       "duration_s": -1,
       "overrides": {"control": {"mode": "off"}},
       "faults": [
         {"type": "loss_of_effectiveness", "alpha": 1.5, "start_s": 80, "end_s": 70},
         {"type": "leak", "area_m2": 0},
         {"type": "additive"},
         {"kind": "leak"}
       ]
     })",
     {"duration_s must be in (0, 1e+06], got -1", "overrides.control.mode must be one of " + kModes + R"(, got "off")",
      "faults[0].end_s must be > start_s (80), got 70", "faults[0].alpha must be in (0, 1], got 1.5",
      "faults[1].area_m2 must be > 0, got 0", "faults[2].amplitude_m3_s is required (a number in [-1, 1])",
      "faults[3].type is required (one of " + kFaultTypes + ")",
      "faults[3].kind is not a known key (known here: alpha, amplitude_m3_s, area_m2, end_s, name, period_s, "
      "start_s, type)"}},
};

INSTANTIATE_TEST_SUITE_P(ScenarioDocuments, MalformedScenario, testing::ValuesIn(kMalformedScenarios), case_name);

TEST(ParseRun, ReportsSyntaxErrorsOfBothDocuments) {
  const auto problems = problems_of([] { (void)tank::config::parse_run("{", "tankd.json", "[", "s.json"); });
  ASSERT_EQ(problems.size(), 2U);
  EXPECT_THAT(problems[0], AllOf(StartsWith("tankd.json: invalid JSON: "), HasSubstr("line 1")));
  EXPECT_THAT(problems[1], AllOf(StartsWith("s.json: invalid JSON: "), HasSubstr("line 1")));
}

TEST(ParseRun, ReportsProblemsOfConfigAndScenarioTogether) {
  const auto problems = problems_of([] {
    (void)tank::config::parse_run(R"({"model": {"tank_area_m2": -1}})", "tankd.json",
                                  R"({"duration_s": 150, "faults": [{"type": "leak"}]})", "s.json");
  });
  EXPECT_THAT(problems, testing::ElementsAre("model.tank_area_m2 must be > 0, got -1",
                                             "faults[0].area_m2 is required (a number > 0)"));
}

TEST(ConfigError, WhatJoinsEveryProblemOnItsOwnLine) {
  const ConfigError e({"first problem", "second problem"});
  EXPECT_STREQ(e.what(), "first problem\nsecond problem");
  EXPECT_THAT(e.problems(), testing::ElementsAre("first problem", "second problem"));
}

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
