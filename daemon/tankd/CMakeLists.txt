# tank::daemon: tankd's parts as a library, so tests drive the same code; the
# executable only parses arguments and calls in.
tank_library(tank_daemon LAYER daemon
  SOURCES src/telemetry_server.cpp src/command_handler.cpp src/command_stream.cpp src/command_server.cpp
          src/latency_histogram.cpp src/rt_loop.cpp src/rt_setup.cpp src/notify.cpp src/journal.cpp
          src/driver_factory.cpp
          # the I/O loop: its wiring, and one file per job (headers private to tank::daemon)
          src/daemon.cpp src/signals.cpp src/signals.hpp src/last_gasp.cpp src/last_gasp.hpp src/reload.cpp src/reload.hpp
          src/command_dispatch.cpp src/command_dispatch.hpp src/event_log.cpp src/event_log.hpp
          src/telemetry_publisher.cpp src/telemetry_publisher.hpp src/status.cpp src/status.hpp
          src/watchdog.cpp src/watchdog.hpp
  HEADERS include/tank/daemon/rt_types.hpp include/tank/daemon/spsc_ring.hpp
          include/tank/daemon/latency_histogram.hpp include/tank/daemon/rt_setup.hpp
          include/tank/daemon/rt_loop.hpp include/tank/daemon/notify.hpp include/tank/daemon/journal.hpp
          include/tank/daemon/rate_limit.hpp include/tank/daemon/command_handler.hpp
          include/tank/daemon/command_stream.hpp include/tank/daemon/command_server.hpp
          include/tank/daemon/telemetry_server.hpp include/tank/daemon/driver_factory.hpp
          include/tank/daemon/daemon.hpp include/tank/daemon/event_entries.hpp
          include/tank/daemon/experiment_slot.hpp
  PUBLIC tank::ipc tank::drivers tank::sim_driver tank::config tank::experiment tank::control spdlog::spdlog Threads::Threads
  PRIVATE PkgConfig::SYSTEMD)

tank_executable(tankd SOURCES src/tankd_main.cpp LIBS tank::daemon tank::cli INSTALL MAN man/tankd.8)
