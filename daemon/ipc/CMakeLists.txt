# tank::ipc: what tankd and its clients share without the RT loop: Unix
# sockets, the telemetry line (sample and encoding), the line reader and the
# client of tankd's sockets.
tank_library(tank_ipc LAYER ipc
  SOURCES src/unix_socket.cpp src/telemetry_fields.cpp src/telemetry_json.cpp src/line_reader.cpp src/client.cpp
  HEADERS include/tank/ipc/unix_socket.hpp include/tank/ipc/telemetry_sample.hpp include/tank/ipc/telemetry_fields.hpp
          include/tank/ipc/telemetry_json.hpp include/tank/ipc/line_reader.hpp include/tank/ipc/client.hpp
  PUBLIC tank::drivers tank::experiment tank::sys nlohmann_json::nlohmann_json)
add_subdirectory(reference)
