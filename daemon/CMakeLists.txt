# The daemon's parts as a library, so tests drive the same code; the
# executables only parse arguments and call in.
add_library(tank_daemon STATIC
  src/unix_socket.cpp
  src/telemetry_json.cpp
  src/telemetry_server.cpp
  src/command_handler.cpp
  src/command_stream.cpp
  src/command_server.cpp
  src/latency_histogram.cpp
  src/rt_loop.cpp
  src/rt_setup.cpp
  src/notify.cpp
  src/daemon.cpp)
add_library(tank::daemon ALIAS tank_daemon)
target_include_directories(tank_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tank_daemon
  PUBLIC tank::drivers tank::config tank::control nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads
  PRIVATE PkgConfig::SYSTEMD tank_warnings)
target_compile_definitions(tank_daemon PUBLIC TANK_VERSION="${PROJECT_VERSION}")

add_executable(tankd src/tankd_main.cpp)
target_link_libraries(tankd PRIVATE tank::daemon CLI11::CLI11 tank_warnings)

add_executable(tankctl src/tankctl_main.cpp)
target_link_libraries(tankctl PRIVATE tank::daemon CLI11::CLI11 tank_warnings)
