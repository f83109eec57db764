// How tankctl shows the numbers of a status object or a telemetry line: "-"
// for what is missing or not finite, "?" for a missing string.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace tank::tankctl {

std::string string_or_unknown(const nlohmann::json& j, const char* key);
// The `faults` array as "a,b", "-" when empty.
std::string faults_text(const nlohmann::json& j);
double number_or_nan(const nlohmann::json& j, const char* key);
// printf of one double; "-" when it is not finite.
std::string format_number(const char* format, double v);
std::string mm_text(double m);
std::string l_min_text(double m3_s);
// "1d 02h 03m 04s", "2h 03m 04s", "3m 04s" or "4.0 s".
std::string duration_text(double s);

// The safety state of a status object or a telemetry line, with "(latched:
// tankctl acknowledge)" when its row says it holds until acknowledged.
std::string state_text(const nlohmann::json& j);
// The pump's report (`pump`): delivered flow, age, fault bits; "-" before the
// first PumpStatus, "- (this tankd reports none)" without the object.
std::string pump_text(const nlohmann::json& j);
// The diagnosis (`fault.class` and its magnitude, onset, `fault.sensor_check`).
std::string diagnosis_text(const nlohmann::json& j);
// The residuals (`residual`) in an operator's units.
std::string residuals_text(const nlohmann::json& j);
// The diagnosis in a few words for tankctl watch: "-", "leak 1.50 L/min",
// "pump alpha 0.70", "sensor -120.0 mm jump", ...
std::string diagnosis_brief(const nlohmann::json& j);

}  // namespace tank::tankctl
