// The telemetry line: its fields, types, nulls and faults as the encoder
// writes them (the schema they validate against: telemetry_schema_test.cpp).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "telemetry_line_samples.hpp"

namespace {

using namespace tank::test::telemetry_line;

TEST(TelemetryJson, HasEveryRequiredFieldWithTheRightType) {
  const json j = parse_line(encode_telemetry_line(typical_sample(), 77, kTiming));
  ASSERT_TRUE(j.is_object());

  const std::vector<std::string> unsigned_fields = {"v", "seq", "cycle"};
  const std::vector<std::string> number_fields = {
      "t_s",       "wall_s", "level_m",   "level_delayed_m", "setpoint_m",    "u_nom_m3_s",   "u_add_m3_s",
      "u_m3_s",    "flow_m3_s", "v_m2",   "vdot_m2_s",       "u_active_m3_s", "prediction_m", "delta_hat_m_s",
      "sensor_age_ms"};
  for (const auto& k : unsigned_fields) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k].is_number_unsigned()) << k;
  }
  for (const auto& k : number_fields) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k].is_number()) << k << " = " << j[k];
  }
  for (const char* k : {"state", "mode", "law"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k].is_string()) << k;
  }
  ASSERT_TRUE(j.contains("faults"));
  EXPECT_TRUE(j["faults"].is_array());
  ASSERT_TRUE(j.contains("rt"));
  EXPECT_TRUE(j["rt"].is_boolean());
  ASSERT_TRUE(j.contains("fault"));
  EXPECT_TRUE(j["fault"].at("detected").is_boolean());
  for (const char* k : {"since_s", "lost_flow_m3_s", "alpha_apparent"}) {
    EXPECT_TRUE(j["fault"].at(k).is_null()) << k << ": no estimate while no fault is detected";
  }

  ASSERT_TRUE(j.contains("driver"));
  const json& d = j["driver"];
  ASSERT_TRUE(d.is_object());
  for (const char* k : {"read", "write"}) EXPECT_TRUE(d.at(k).is_string()) << k;
  for (const char* k :
       {"samples", "commands", "tx_dropped", "rx_discarded", "io_errors", "reattaches", "error_frames"}) {
    EXPECT_TRUE(d.at(k).is_number_unsigned()) << k;
  }
  EXPECT_TRUE(d.at("bus_state").is_string());
  for (const char* k : {"rx_bound_hits", "rx_overflows", "babble_events"}) {
    EXPECT_TRUE(d.at(k).is_number_unsigned()) << k;
  }
  EXPECT_TRUE(d.at("babbling").is_boolean());
  EXPECT_TRUE(d.at("sensor_frames_hz").is_number());
  ASSERT_TRUE(d.at("e2e").is_object());
  for (const char* k : {"crc", "dlc", "repetition", "sequence", "lost_frames", "timeouts", "insertion"}) {
    EXPECT_TRUE(d["e2e"].at(k).is_number_unsigned()) << k;
  }

  ASSERT_TRUE(j.contains("timing"));
  const json& tm = j["timing"];
  ASSERT_TRUE(tm.is_object());
  for (const char* k :
       {"latency_us", "compute_us", "latency_p50_us", "latency_p99_us", "latency_max_us", "compute_p99_us"}) {
    EXPECT_TRUE(tm.at(k).is_number()) << k;
  }
  EXPECT_TRUE(tm.at("overruns").is_number_unsigned());

  // That the line holds nothing but the table's rows is telemetry_fields_test's
  // (EveryReaderGivesTheLinesValue): a new row needs no line here.

  // Values and units.
  EXPECT_EQ(j["seq"], 77U);
  EXPECT_EQ(j["cycle"], 1234U);
  EXPECT_DOUBLE_EQ(j["t_s"].get<double>(), 12.34 + 12.34);
  EXPECT_NEAR(j["wall_s"].get<double>(), 1'700'000'000.123456789, 1e-6);
  EXPECT_EQ(j["state"], "running");
  EXPECT_EQ(j["mode"], "ftc");
  EXPECT_EQ(j["law"], "ok");
  EXPECT_EQ(j["rt"], true);
  EXPECT_DOUBLE_EQ(j["setpoint_m"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(j["flow_m3_s"].get<double>(), 1.244e-4);
  EXPECT_DOUBLE_EQ(j["v_m2"].get<double>(), 8.45e-7);
  EXPECT_DOUBLE_EQ(j["vdot_m2_s"].get<double>(), -1.2e-8);
  EXPECT_DOUBLE_EQ(j["sensor_age_ms"].get<double>(), 3.5);
  EXPECT_EQ(d["read"], "ok");
  EXPECT_EQ(d["samples"], 1234U);
  EXPECT_EQ(d["tx_dropped"], 1U);
  EXPECT_EQ(d["reattaches"], 4U);
  EXPECT_EQ(d["rx_bound_hits"], 17U);
  EXPECT_EQ(d["rx_overflows"], 250U);
  EXPECT_EQ(d["babbling"], true);
  EXPECT_EQ(d["babble_events"], 2U);
  EXPECT_DOUBLE_EQ(d["sensor_frames_hz"].get<double>(), 9100.0);
  EXPECT_DOUBLE_EQ(tm["latency_us"].get<double>(), 42.0);
  EXPECT_DOUBLE_EQ(tm["compute_us"].get<double>(), 7.5);
  EXPECT_EQ(tm["overruns"], 2U);
  EXPECT_DOUBLE_EQ(tm["latency_p50_us"].get<double>(), 21.5);
  EXPECT_DOUBLE_EQ(tm["latency_p99_us"].get<double>(), 80.25);
  EXPECT_DOUBLE_EQ(tm["latency_max_us"].get<double>(), 140.0);
  EXPECT_DOUBLE_EQ(tm["compute_p99_us"].get<double>(), 12.0);
}

TEST(TelemetryJson, ADetectedFaultCarriesItsOnsetAndEstimate) {
  TelemetrySample s = typical_sample();
  s.mode = ControlMode::active_ftc;
  s.prediction_m = 0.4012;
  s.delta_hat_m_s = -2.1e-3;
  s.fault_detected = true;
  s.fault_since_ns = 80'250'000'000;
  s.fault_lost_flow_m3_s = 3.3e-5;
  s.fault_alpha_apparent = 0.72;
  const json j = parse_line(encode_telemetry_line(s, 9, kTiming));
  EXPECT_EQ(j["mode"], "active_ftc");
  EXPECT_DOUBLE_EQ(j["prediction_m"].get<double>(), 0.4012);
  EXPECT_DOUBLE_EQ(j["delta_hat_m_s"].get<double>(), -2.1e-3);
  EXPECT_EQ(j["fault"]["detected"], true);
  EXPECT_DOUBLE_EQ(j["fault"]["since_s"].get<double>(), 80.25) << "on the clock of t_s";
  EXPECT_DOUBLE_EQ(j["fault"]["lost_flow_m3_s"].get<double>(), 3.3e-5);
  EXPECT_DOUBLE_EQ(j["fault"]["alpha_apparent"].get<double>(), 0.72);
}

TEST(TelemetryJson, EnumStringsFollowTheSample) {
  TelemetrySample s = typical_sample();
  s.state = SafetyState::stopped;
  s.mode = ControlMode::nominal;
  s.law_status = ControlStatus::saturated_high;
  s.read_status = DriverStatus::no_new_sample;
  s.write_status = DriverStatus::unavailable;
  s.rt = false;
  json j = parse_line(encode_telemetry_line(s, 1, kTiming));
  EXPECT_EQ(j["state"], "stopped");
  EXPECT_EQ(j["mode"], "nominal");
  EXPECT_EQ(j["law"], "saturated_high");
  EXPECT_EQ(j["driver"]["read"], "no_new_sample");
  EXPECT_EQ(j["driver"]["write"], "unavailable");
  EXPECT_EQ(j["rt"], false);

  // The encoder reuses its object between lines: nothing may leak over.
  s = typical_sample();
  s.write_status = DriverStatus::io_error;
  j = parse_line(encode_telemetry_line(s, 2, kTiming));
  EXPECT_EQ(j["state"], "running");
  EXPECT_EQ(j["mode"], "ftc");
  EXPECT_EQ(j["law"], "ok");
  EXPECT_EQ(j["driver"]["read"], "ok");
  EXPECT_EQ(j["driver"]["write"], "io_error");
}

TEST(TelemetryJson, NonFiniteNumbersAreNull) {
  TelemetrySample s = typical_sample();
  s.level_m = kNaN;
  s.level_delayed_m = kInf;
  s.u_nom_m3_s = -kInf;
  s.v_m2 = kNaN;
  s.sensor_age_ms = kInf;
  const TimingSummary timing{kNaN, kInf, 5.0, -kInf};
  const std::string line = encode_telemetry_line(s, 3, timing);
  EXPECT_EQ(line.find("nan"), std::string::npos) << line;
  EXPECT_EQ(line.find("inf"), std::string::npos) << line;
  const json j = parse_line(line);
  for (const char* k : {"level_m", "level_delayed_m", "u_nom_m3_s", "v_m2", "sensor_age_ms"}) EXPECT_TRUE(j.at(k).is_null()) << k;
  EXPECT_TRUE(j["timing"]["latency_p50_us"].is_null());
  EXPECT_TRUE(j["timing"]["latency_p99_us"].is_null());
  EXPECT_TRUE(j["timing"]["compute_p99_us"].is_null());
  EXPECT_DOUBLE_EQ(j["timing"]["latency_max_us"].get<double>(), 5.0);
  // Finite neighbours are untouched.
  EXPECT_DOUBLE_EQ(j["setpoint_m"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(j["u_m3_s"].get<double>(), 1.244e-4);

  // And the next finite line has numbers again.
  const json k = parse_line(encode_telemetry_line(typical_sample(), 4, kTiming));
  EXPECT_TRUE(k["level_m"].is_number());
  EXPECT_TRUE(k["timing"]["latency_p50_us"].is_number());
}

std::vector<std::string> faults_of(const TelemetrySample& s) {
  return parse_line(encode_telemetry_line(s, 0, kTiming))["faults"].get<std::vector<std::string>>();
}

TEST(TelemetryJson, FaultsNameTheSafetyFaultAndThePlantFaults) {
  TelemetrySample s = typical_sample();
  EXPECT_TRUE(faults_of(s).empty());

  // Safety states that are faults appear; the others do not.
  for (SafetyState st : {SafetyState::sensor_timeout, SafetyState::sensor_invalid, SafetyState::sensor_nan,
                         SafetyState::high_high, SafetyState::driver_fault, SafetyState::babbling}) {
    s.state = st;
    EXPECT_EQ(faults_of(s), std::vector<std::string>{tank::control::to_string(st)});
  }
  for (SafetyState st : {SafetyState::startup, SafetyState::running, SafetyState::stopped}) {
    s.state = st;
    EXPECT_TRUE(faults_of(s).empty()) << tank::control::to_string(st);
  }

  // Every plant fault bit, by its config name.
  s.state = SafetyState::running;
  for (std::size_t i = 0; i < tank::config::kFaultTypeCount; ++i) {
    const auto t = static_cast<FaultType>(i);
    s.plant_faults = bit(t);
    EXPECT_EQ(faults_of(s), std::vector<std::string>{tank::config::to_string(t)});
  }

  // Several at once: the safety state first, then the plant faults in bit order.
  s.state = SafetyState::high_high;
  s.plant_faults = bit(FaultType::leak) | bit(FaultType::loss_of_effectiveness) | bit(FaultType::additive);
  EXPECT_EQ(faults_of(s), (std::vector<std::string>{to_string(SafetyState::high_high),
                                                    to_string(FaultType::loss_of_effectiveness),
                                                    to_string(FaultType::leak), to_string(FaultType::additive)}));

  // The safety state sensor_nan caused by the plant fault sensor_nan: once.
  s.state = SafetyState::sensor_nan;
  s.plant_faults = bit(FaultType::sensor_nan) | bit(FaultType::leak);
  EXPECT_EQ(faults_of(s), (std::vector<std::string>{"sensor_nan", "leak"}));

  // Bits above the known fault types are ignored.
  s.state = SafetyState::running;
  s.plant_faults = static_cast<tank::drivers::FaultMask>(0x8000U | bit(FaultType::sensor_silence));
  EXPECT_EQ(faults_of(s), std::vector<std::string>{"sensor_silence"});

  // Cleared on the next line.
  EXPECT_TRUE(faults_of(typical_sample()).empty());
}

}  // namespace
