// How tankctl status and watch show the pump's report and the diagnosis:
// each value in an operator's units, "-" for what is null, the magnitude that
// belongs to the class, and a latched state marked as needing an
// acknowledgement.
#include <gtest/gtest.h>

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

#include "format.hpp"
// The implementation itself: tankctl is a program, and a source belongs to one target.
#include "format.cpp"  // NOLINT(bugprone-suspicious-include)
#include "tank/control/safety.hpp"

namespace {

using nlohmann::json;
using namespace tank::tankctl;

json status_with(json fault, json pump = json(), json residual = json()) {
  json st = {{"state", "running"}, {"fault", std::move(fault)}};
  if (!pump.is_null()) st["pump"] = std::move(pump);
  if (!residual.is_null()) st["residual"] = std::move(residual);
  return st;
}

TEST(TankctlFormat, LatchedStatesSayHowToReleaseThem) {
  std::size_t latched = 0;
  for (const auto& row : tank::control::kSafetyStates) {
    const std::string name(row.name);
    const std::string shown = state_text(json{{"state", name}});
    if (row.latched) {
      ++latched;
      EXPECT_EQ(shown, name + " (latched: tankctl acknowledge)");
    } else {
      EXPECT_EQ(shown, name) << "not latched: it clears with its cause";
    }
  }
  EXPECT_GE(latched, 3U) << "the diagnosis's sensor states, fault_stop and accommodation_limit latch";
  EXPECT_EQ(state_text(json::object()), "?");
}

TEST(TankctlFormat, PumpReportInOperatorsUnits) {
  EXPECT_EQ(pump_text(json::object()), "- (this tankd reports none)");
  EXPECT_EQ(pump_text(json{{"pump", {{"flow_m3_s", nullptr}, {"age_ms", nullptr}, {"fault_bits", nullptr}}}}),
            "- (no PumpStatus yet)");
  EXPECT_EQ(pump_text(json{{"pump", {{"flow_m3_s", 1.0e-4}, {"age_ms", 12.4}, {"fault_bits", 0}}}}),
            "delivers 6.00 L/min, report 12 ms old, fault bits 0x00");
  EXPECT_EQ(pump_text(json{{"pump", {{"flow_m3_s", 0.0}, {"age_ms", 3.0}, {"fault_bits", 5.0}}}}),
            "delivers 0.00 L/min, report 3 ms old, fault bits 0x05 (PUMP FAULT)");
}

TEST(TankctlFormat, DiagnosisShowsTheMagnitudeOfItsClass) {
  EXPECT_EQ(diagnosis_text(json::object()), "- (this tankd reports none)");
  EXPECT_EQ(diagnosis_text(status_with({{"class", "none"}, {"sensor_check", "ok"}})),
            "nothing isolated; sensor check ok");
  EXPECT_EQ(diagnosis_text(status_with({{"class", "leak"},
                                        {"leak_flow_m3_s", 2.5e-5},
                                        {"alpha", nullptr},
                                        {"onset_s", 20.04},
                                        {"isolated_s", 21.5},
                                        {"sensor_check", "ok"}})),
            "leak: lost 1.50 L/min, onset t = 20.0 s, isolated t = 21.5 s; sensor check ok");
  EXPECT_EQ(diagnosis_text(status_with({{"class", "pump"}, {"alpha", 0.7}, {"sensor_check", "ok"}})),
            "pump: alpha 0.70, onset t = - s, isolated t = - s; sensor check ok");
  EXPECT_EQ(diagnosis_text(status_with({{"class", "sensor"}, {"sensor_offset_m", -0.12}, {"sensor_check", "jump"}})),
            "sensor: offset -120.0 mm, onset t = - s, isolated t = - s; sensor check jump");
}

TEST(TankctlFormat, ResidualsInOperatorsUnits) {
  EXPECT_EQ(residuals_text(json::object()), "- (this tankd reports none)");
  const json st = status_with(
      json::object(), json(),
      {{"pump_m3_s", -1.0e-5}, {"mass_m_s", -1.5e-4}, {"jump_m", 0.002}, {"twin_level_m", nullptr}});
  EXPECT_EQ(residuals_text(st), "pump -0.60 L/min, mass -0.150 mm/s, jump 2.0 mm");
  const json twin = status_with(json::object(), json(),
                                {{"pump_m3_s", 0.0}, {"mass_m_s", 0.0}, {"jump_m", 0.0}, {"twin_level_m", 0.52}});
  EXPECT_EQ(residuals_text(twin), "pump +0.00 L/min, mass +0.000 mm/s, jump 0.0 mm, twin level 520.0 mm");
}

TEST(TankctlFormat, WatchsBriefDiagnosis) {
  EXPECT_EQ(diagnosis_brief(json::object()), "-");
  EXPECT_EQ(diagnosis_brief(status_with({{"class", "none"}, {"sensor_check", "ok"}})), "-");
  EXPECT_EQ(diagnosis_brief(status_with({{"class", "none"}, {"sensor_check", "flatline"}})), "sensor flatline");
  EXPECT_EQ(diagnosis_brief(status_with({{"class", "pump_or_leak"}, {"leak_flow_m3_s", 2.5e-5}, {"sensor_check", "ok"}})),
            "pump_or_leak 1.50 L/min");
  EXPECT_EQ(diagnosis_brief(status_with({{"class", "pump"}, {"alpha", 0.7}, {"sensor_check", "ok"}})), "pump alpha 0.70");
  EXPECT_EQ(diagnosis_brief(status_with({{"class", "sensor"}, {"sensor_offset_m", 0.03}, {"sensor_check", "jump"}})),
            "sensor +30.0 mm jump");
  EXPECT_EQ(diagnosis_brief(status_with({{"class", "unknown"}, {"sensor_check", "ok"}})), "unknown");
}

}  // namespace
