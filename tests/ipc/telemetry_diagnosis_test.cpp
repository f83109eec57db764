// The pump's report and the diagnosis in the telemetry line: each value is
// null exactly when it has no meaning (no PumpStatus yet, nothing isolated, a
// magnitude of another class, a residual not computable), and the names come
// from the diagnosis's tables.
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "tank/control/diagnosis_types.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "telemetry_line_samples.hpp"

namespace {

using nlohmann::json;
using tank::control::FaultClass;
using tank::control::SensorVerdict;
using tank::ipc::encode_telemetry_line;
using tank::ipc::TelemetrySample;
using tank::ipc::TimingSummary;
using tank::test::telemetry_line::typical_sample;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json line_of(const TelemetrySample& s) { return json::parse(encode_telemetry_line(s, 7, TimingSummary{})); }

// A sample whose diagnosis has isolated `c`, with every magnitude set (the
// encoder, not the sample, decides which of them the line shows).
TelemetrySample isolated(FaultClass c) {
  TelemetrySample s = typical_sample();
  s.diagnosis.fault_class = c;
  s.diagnosis.alpha = 0.7;
  s.diagnosis.leak_flow_m3_s = 2.5e-5;
  s.diagnosis.sensor_offset_m = -0.12;
  s.diagnosis_onset_ns = 20'000'000'000;
  s.diagnosis_isolated_ns = 21'500'000'000;
  return s;
}

TEST(TelemetryDiagnosis, PumpFieldsAreNullUntilTheFirstPumpStatus) {
  TelemetrySample s = typical_sample();
  s.pump_flow_m3_s = 1.1e-4;
  s.pump_age_ms = 12.0;
  s.pump_fault_bits = 0;
  s.pump_status_seen = false;
  const json none = line_of(s);
  for (const char* k : {"flow_m3_s", "age_ms", "fault_bits"}) EXPECT_TRUE(none["pump"][k].is_null()) << k;

  s.pump_status_seen = true;
  s.pump_fault_bits = 5;
  const json seen = line_of(s);
  EXPECT_DOUBLE_EQ(seen["pump"]["flow_m3_s"].get<double>(), 1.1e-4);
  EXPECT_DOUBLE_EQ(seen["pump"]["age_ms"].get<double>(), 12.0);
  EXPECT_EQ(seen["pump"]["fault_bits"].get<double>(), 5.0) << "the bits as an integer value";
}

TEST(TelemetryDiagnosis, NothingIsolatedGivesClassNoneAndNullTimesAndMagnitudes) {
  const json l = line_of(typical_sample());
  EXPECT_EQ(l["fault"]["class"], "none");
  EXPECT_EQ(l["fault"]["sensor_check"], "ok");
  for (const char* k : {"onset_s", "isolated_s", "alpha", "leak_flow_m3_s", "sensor_offset_m"}) {
    EXPECT_TRUE(l["fault"][k].is_null()) << k;
  }
  EXPECT_TRUE(l["residual"]["twin_level_m"].is_null()) << "NaN while nothing is isolated";
  EXPECT_EQ(l["fault"]["detected"], false) << "the detector's fields stay as they were";
}

TEST(TelemetryDiagnosis, OnsetAndIsolationAreOnTheClockOfT) {
  const json l = line_of(isolated(FaultClass::leak));
  EXPECT_DOUBLE_EQ(l["fault"]["onset_s"].get<double>(), 20.0);
  EXPECT_DOUBLE_EQ(l["fault"]["isolated_s"].get<double>(), 21.5);
}

TEST(TelemetryDiagnosis, EachMagnitudeShowsOnlyForItsClass) {
  struct Case {
    FaultClass c;
    bool alpha, leak, offset;
  };
  for (const Case& k : {Case{FaultClass::none, false, false, false}, Case{FaultClass::pump, true, false, false},
                        Case{FaultClass::leak, false, true, false}, Case{FaultClass::sensor, false, false, true},
                        Case{FaultClass::pump_or_leak, false, true, false},
                        Case{FaultClass::unknown, false, false, false}}) {
    const json f = line_of(isolated(k.c))["fault"];
    const std::string name = tank::control::to_string(k.c);
    EXPECT_EQ(f["class"], name);
    EXPECT_EQ(!f["alpha"].is_null(), k.alpha) << name;
    EXPECT_EQ(!f["leak_flow_m3_s"].is_null(), k.leak) << name;
    EXPECT_EQ(!f["sensor_offset_m"].is_null(), k.offset) << name;
  }
  EXPECT_DOUBLE_EQ(line_of(isolated(FaultClass::pump))["fault"]["alpha"].get<double>(), 0.7);
  EXPECT_DOUBLE_EQ(line_of(isolated(FaultClass::pump_or_leak))["fault"]["leak_flow_m3_s"].get<double>(), 2.5e-5);
  EXPECT_DOUBLE_EQ(line_of(isolated(FaultClass::sensor))["fault"]["sensor_offset_m"].get<double>(), -0.12);
}

TEST(TelemetryDiagnosis, SensorCheckNamesTheVerdict) {
  TelemetrySample s = isolated(FaultClass::sensor);
  for (const auto& v : tank::control::kSensorVerdicts) {
    s.diagnosis.sensor = v.value;
    EXPECT_EQ(line_of(s)["fault"]["sensor_check"], std::string(v.name));
  }
}

TEST(TelemetryDiagnosis, ResidualsAreNumbersAndNullWhenNotFinite) {
  TelemetrySample s = isolated(FaultClass::leak);
  s.diagnosis.residual_pump_m3_s = -3.0e-6;
  s.diagnosis.residual_mass_m_s = -1.5e-4;
  s.diagnosis.residual_jump_m = 0.002;
  s.diagnosis.twin_level_m = 0.52;
  const json r = line_of(s)["residual"];
  EXPECT_DOUBLE_EQ(r["pump_m3_s"].get<double>(), -3.0e-6);
  EXPECT_DOUBLE_EQ(r["mass_m_s"].get<double>(), -1.5e-4);
  EXPECT_DOUBLE_EQ(r["jump_m"].get<double>(), 0.002);
  EXPECT_DOUBLE_EQ(r["twin_level_m"].get<double>(), 0.52);
  s.diagnosis.residual_mass_m_s = kNaN;
  s.diagnosis.residual_jump_m = std::numeric_limits<double>::infinity();
  const json n = line_of(s)["residual"];
  EXPECT_TRUE(n["mass_m_s"].is_null());
  EXPECT_TRUE(n["jump_m"].is_null());
}

TEST(TelemetryDiagnosis, StatusCarriesTheDiagnosisAndThePumpsReport) {
  TelemetrySample s = isolated(FaultClass::pump);
  s.pump_status_seen = true;
  s.pump_flow_m3_s = 8.0e-5;
  json status = json::object();
  tank::ipc::put_status_fields(status, s);
  EXPECT_EQ(status["fault"]["class"], "pump");
  EXPECT_DOUBLE_EQ(status["fault"]["alpha"].get<double>(), 0.7);
  EXPECT_DOUBLE_EQ(status["pump"]["flow_m3_s"].get<double>(), 8.0e-5);
  EXPECT_TRUE(status["residual"].contains("mass_m_s"));
}

}  // namespace
