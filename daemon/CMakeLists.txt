# tankd and its clients, lowest first:
#   ipc/      tank::ipc      what tankd and its clients share: Unix sockets, the telemetry sample and line
#   monitor/  tank::monitor  tank-monitor: telemetry reader, metrics, event hub, HTTP server; tank-monitor
#   tankd/    tank::daemon   the RT loop, the I/O loop, the servers, journal, notify; tankd
#   tankctl/  tankctl        the client (only tank::ipc, tank::config, tank::cli)
#   names/    tank-names     the enumerations' names for the other languages (a build and test tool)
add_subdirectory(ipc)
add_subdirectory(monitor)
# Their build folders are named apart from the programs: tankd and tankctl
# land in build/daemon/ (tank_executable), where a folder build/daemon/tankd
# would stand in their way.
add_subdirectory(tankd tankd-build)
add_subdirectory(tankctl tankctl-build)
add_subdirectory(names)
