# tank::ipc: what tankd and its clients share without the RT loop: Unix
# sockets, the telemetry line (sample and encoding).
tank_library(tank_ipc LAYER ipc
  SOURCES src/unix_socket.cpp src/telemetry_fields.cpp src/telemetry_json.cpp
  HEADERS include/tank/ipc/unix_socket.hpp include/tank/ipc/telemetry_sample.hpp include/tank/ipc/telemetry_fields.hpp
          include/tank/ipc/telemetry_json.hpp
  PUBLIC tank::drivers tank::sys nlohmann_json::nlohmann_json)
add_subdirectory(reference)
