// Validation of tankd's config (config/tankd.json): every malformed document
// is rejected with a ConfigError whose problems name the key path and the
// value found, all of them at once (a table of documents).
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "config_test_support.hpp"
#include "tank/config/config.hpp"

namespace {

using namespace tank::config::validation_test;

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
    // What the law and the diagnosis require on tankd's grid (the checks their constructors make).
    {"ObserverTooFastForTheLoop",
     R"({"control": {"active": {"observer_bandwidth_rad_s": 150}}})",
     {"control.active.observer_bandwidth_rad_s (150.0 rad/s) x loop.period_ms (10.0 ms) must be < 1, got 1.5; lower "
      "control.active.observer_bandwidth_rad_s below 100.0 rad/s or shorten loop.period_ms"}},
    {"RuleObserverTooFastForASlowLoop",
     R"({"loop": {"period_ms": 250}, "telemetry": {"rate_hz": 4}, "safety": {"sensor_timeout_ms": 300}})",
     {"the observer bandwidth the rule derives from control.input_delay_s (0.0 s), 4.0 rad/s, x loop.period_ms "
      "(250.0 ms) must be < 1, got 1.0; lower control.active.observer_bandwidth_rad_s below 4.0 rad/s or shorten "
      "loop.period_ms"}},
    {"LoopTooSlowForTheDiagnosis",
     R"({"loop": {"period_ms": 1000}, "telemetry": {"rate_hz": 1}, "safety": {"sensor_timeout_ms": 2000},
         "control": {"active": {"observer_bandwidth_rad_s": 0.5}}})",
     {"loop.period_ms must be < 1000.0 ms: the diagnosis's mass-balance observer (bandwidth 1.0 rad/s) needs "
      "bandwidth x period < 1, got 1000.0 ms"}},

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
     {R"("" is not a known key (known here: $schema, control, diagnosis, driver, experiment, loop, model, monitor, plant, safety, sim, telemetry))"}},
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
      "extra is not a known key (known here: $schema, control, diagnosis, driver, experiment, loop, model, monitor, plant, safety, "
      "sim, telemetry)"}},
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
    {"PumpStatusModeUnknown", R"({"driver": {"socketcan": {"pump_status": "sometimes"}}})",
     {"driver.socketcan.pump_status must be one of " + one_of(tank::control::kPumpStatusModeNames) +
      R"(, got "sometimes")"}},
    {"PumpReportsFlowNotABool", R"({"plant": {"pump_reports_flow": 1}})",
     {"plant.pump_reports_flow must be true or false, got 1"}},
    {"FlowNoiseNegative", R"({"sim": {"flow_noise_m3_s": -1e-6}})",
     {"sim.flow_noise_m3_s must be in [0, 1], got -1e-06"}},
    {"DiagnosisNoisesNegative", R"({"diagnosis": {"sensor_noise_m": -0.001, "flow_noise_m3_s": -1}})",
     {"diagnosis.sensor_noise_m must be in [0, 1], got -0.001", "diagnosis.flow_noise_m3_s must be in [0, 1], got -1"}},
    {"DiagnosisResolutionZero", R"({"diagnosis": {"sensor_resolution_m": 0}})",
     {"diagnosis.sensor_resolution_m must be in (0, 0.1], got 0"}},
    {"DiagnosisReactionUnknown", R"({"diagnosis": {"on_pump_fault": "ignore", "on_leak": "Stop"}})",
     {"diagnosis.on_pump_fault must be one of " + one_of(tank::control::kFaultReactionNames) + R"(, got "ignore")",
      "diagnosis.on_leak must be one of " + one_of(tank::control::kFaultReactionNames) + R"(, got "Stop")"}},
    {"DiagnosisTwinMarginNegative", R"({"diagnosis": {"twin_margin_m": -0.01}})",
     {"diagnosis.twin_margin_m must be >= 0, got -0.01"}},
    {"DiagnosisTwinMarginAtHighHigh", R"({"diagnosis": {"twin_margin_m": 0.6}})",
     {"diagnosis.twin_margin_m must be < safety.level_high_high_m (0.6), got 0.6"}},
    {"DiagnosisUnknownKey", R"({"diagnosis": {"pump_status": "required"}})",
     {"diagnosis.pump_status is not a known key (known here: flow_noise_m3_s, on_leak, on_pump_fault, "
      "sensor_noise_m, sensor_resolution_m, twin_margin_m)"}},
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
     {"plant.pump_timeout_ms must be in [10, 1000], got 1"}},
    {"PlantPumpTimeoutLongerThanAnyPumpMayHoldACommand", R"({"plant": {"pump_timeout_ms": 60000}})",
     {"plant.pump_timeout_ms must be in [10, 1000], got 60000"}},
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
     {"monitor.port is not a known key (known here: events_hz, header_timeout_s, idle_timeout_s, listen, max_clients, "
      "max_connections, max_connections_per_ip, user, window_s)"}},
    {"EverySyntaxProblemOfOneDocumentWithDuplicates",
     R"({"sim": {"seed": 1, "seed": 2}, "control": {"mode": "ftc", "mode": "nominal"}})",
     {R"(tankd.json: duplicate key "sim.seed")", R"(tankd.json: duplicate key "control.mode")"}},
};

INSTANTIATE_TEST_SUITE_P(ConfigDocuments, MalformedConfig, testing::ValuesIn(kMalformedConfigs), case_name);

}  // namespace
