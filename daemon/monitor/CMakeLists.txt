# tank::monitor: tank-monitor's parts (telemetry reader, metrics, event hub,
# HTTP server on libmicrohttpd). A layer of its own above ipc: it reads the
# telemetry socket like any client and never links the daemon. The dashboard's
# files are embedded, with config/names.json in dashboard.js (the state names,
# which are faults, their colours).
pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd>=0.9.75)
set(tank_dashboard_web ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(tank_dashboard_cpp ${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.cpp)
add_custom_command(
  OUTPUT ${tank_dashboard_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUT=${tank_dashboard_cpp} -DHTML=${tank_dashboard_web}/index.html
          -DJS=${tank_dashboard_web}/dashboard.js -DCSS=${tank_dashboard_web}/dashboard.css
          -DNAMES=${PROJECT_SOURCE_DIR}/config/names.json
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${tank_dashboard_web}/index.html ${tank_dashboard_web}/dashboard.js ${tank_dashboard_web}/dashboard.css
          ${PROJECT_SOURCE_DIR}/config/names.json ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the dashboard's files"
  VERBATIM)
tank_library(tank_monitor LAYER monitor
  SOURCES src/telemetry_frame.cpp src/metrics.cpp src/event_hub.cpp src/telemetry_client.cpp src/http_server.cpp
          src/monitor.cpp ${tank_dashboard_cpp}
  HEADERS include/tank/monitor/telemetry_frame.hpp include/tank/monitor/metrics.hpp
          include/tank/monitor/event_hub.hpp include/tank/monitor/telemetry_client.hpp
          include/tank/monitor/http_server.hpp include/tank/monitor/monitor.hpp
          include/tank/monitor/dashboard_assets.hpp
  PUBLIC tank::ipc tank::config tank::sys nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::MICROHTTPD spdlog::spdlog)

tank_executable(tank-monitor SOURCES src/tank_monitor_main.cpp
  LIBS tank::monitor tank::cli spdlog::spdlog CLI11::CLI11 INSTALL MAN man/tank-monitor.8)
