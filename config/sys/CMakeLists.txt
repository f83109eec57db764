# tank::sys: the process-level basics every layer above uses (the fd wrapper,
# the clocks, the exit codes, the version). No dependency of its own.
tank_library(tank_sys LAYER sys
  SOURCES src/fd.cpp
  HEADERS include/tank/sys/fd.hpp include/tank/sys/clock.hpp include/tank/sys/exit_codes.hpp)
# The one version string every binary's --version prints.
target_compile_definitions(tank_sys PUBLIC TANK_VERSION="${PROJECT_VERSION}")

# tank::build_info: the git description of the tree a binary was built from,
# regenerated at every build (rewritten only when it changed). Its own
# library, so that a new commit relinks only the programs that record it.
set(_git_description_cpp ${CMAKE_CURRENT_BINARY_DIR}/git_description.cpp)
add_custom_target(tank_git_description
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DOUT=${_git_description_cpp}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/git_description.cmake
  BYPRODUCTS ${_git_description_cpp}
  COMMENT "git description of the source tree"
  VERBATIM)
tank_library(tank_build_info LAYER sys
  SOURCES ${_git_description_cpp}
  HEADERS include/tank/sys/build_info.hpp)
add_dependencies(tank_build_info tank_git_description)
