# tank::sys: the process-level basics every layer above uses (the fd wrapper,
# the clocks, the exit codes, the version). No dependency of its own.
tank_library(tank_sys LAYER sys
  SOURCES src/fd.cpp
  HEADERS include/tank/sys/fd.hpp include/tank/sys/clock.hpp include/tank/sys/exit_codes.hpp)
# The one version string every binary's --version prints.
target_compile_definitions(tank_sys PUBLIC TANK_VERSION="${PROJECT_VERSION}")
