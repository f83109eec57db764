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

}  // namespace tank::tankctl
