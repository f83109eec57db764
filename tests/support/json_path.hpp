// A dotted field path of the telemetry table ("driver.e2e.crc") as the JSON
// pointer into a line or a status object ("/driver/e2e/crc").
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

namespace tank::test {

inline nlohmann::json::json_pointer pointer_of(std::string_view dotted_path) {
  std::string p(1, '/');
  p += dotted_path;
  for (char& c : p) c = c == '.' ? '/' : c;
  return nlohmann::json::json_pointer(p);
}

}  // namespace tank::test
