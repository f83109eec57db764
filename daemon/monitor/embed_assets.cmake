# cmake -DOUT=file.cpp -DHTML=... -DJS=... -DCSS=... -DNAMES=config/names.json -P embed_assets.cmake
# Writes the dashboard's files into a C++ source as raw string literals, with
# config/names.json (the safety states' names, faults and colours, generated
# from their C++ table) put into dashboard.js in place of its marker.
function(tank_embed var path)
  file(READ ${path} text)
  string(FIND "${text}" ")tank_asset\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${path} contains the raw-string delimiter )tank_asset\"")
  endif()
  set(${var} "${text}" PARENT_SCOPE)
endfunction()
tank_embed(html ${HTML})
tank_embed(js ${JS})
file(READ ${NAMES} names)
string(STRIP "${names}" names)
set(names_marker "/*@names.json@*/ null")
string(FIND "${js}" "${names_marker}" at)
if(at EQUAL -1)
  message(FATAL_ERROR "${JS} has no ${names_marker} for ${NAMES}")
endif()
string(REPLACE "${names_marker}" "${names}" js "${js}")
string(FIND "${js}" ")tank_asset\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${NAMES} contains the raw-string delimiter )tank_asset\"")
endif()
tank_embed(css ${CSS})
file(WRITE ${OUT}.tmp "// Generated from daemon/monitor/web/ and config/names.json by embed_assets.cmake; edit those files.
#include \"tank/monitor/dashboard_assets.hpp\"

namespace tank::monitor {

std::string_view dashboard_html() {
  static constexpr char s[] = R\"tank_asset(${html})tank_asset\";
  return {s, sizeof s - 1};
}
std::string_view dashboard_js() {
  static constexpr char s[] = R\"tank_asset(${js})tank_asset\";
  return {s, sizeof s - 1};
}
std::string_view dashboard_css() {
  static constexpr char s[] = R\"tank_asset(${css})tank_asset\";
  return {s, sizeof s - 1};
}

}  // namespace tank::monitor
")
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUT}.tmp)
