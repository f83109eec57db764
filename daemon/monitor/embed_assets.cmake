# cmake -DOUT=file.cpp -DHTML=... -DJS=... -DCSS=... -P embed_assets.cmake
# Writes the dashboard's files into a C++ source as raw string literals.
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
tank_embed(css ${CSS})
file(WRITE ${OUT}.tmp "// Generated from daemon/monitor/web/ by embed_assets.cmake; edit those files.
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
