# tankctl: tankd's client. It links only tank::ipc, tank::config, tank::experiment and tank::experiment_figures
# (the run folder and its figure) and tank::cli
# (no RT loop, no libsystemd, no spdlog).
# One file per subcommand family (tankctl.hpp), over tank::ipc's client.
tank_executable(tankctl
  SOURCES src/main.cpp src/tankctl.hpp src/status.cpp src/reload.cpp src/watch.cpp src/record.cpp
          src/commands.cpp src/faults.cpp src/experiment.cpp src/experiment_record.cpp src/experiment_record.hpp src/dbc.cpp src/ndjson_file.cpp src/ndjson_file.hpp src/format.cpp src/format.hpp
          src/telemetry_stream.cpp src/telemetry_stream.hpp
  LIBS tank::ipc tank::config tank::experiment tank::experiment_figures tank::sys tank::cli INSTALL MAN man/tankctl.1)

# tankctl's bash completion, where this system's bash-completion looks
# (its pkg-config completionsdir: /usr/share/bash-completion/completions).
pkg_get_variable(_tank_completions_dir bash-completion completionsdir)
if(NOT _tank_completions_dir)
  set(_tank_completions_dir ${CMAKE_INSTALL_FULL_DATADIR}/bash-completion/completions)
endif()
set(TANK_BASH_COMPLETION_DIR "${_tank_completions_dir}" CACHE PATH "bash-completion's completionsdir")
install(FILES completion/tankctl DESTINATION ${TANK_BASH_COMPLETION_DIR})
