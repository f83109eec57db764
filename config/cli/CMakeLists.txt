# tank::cli: the command-line conventions of every binary (--help, --version,
# usage errors naming what is valid, exit 2), on CLI11; and the generators'
# --write/--check of the files they keep in the source tree.
tank_library(tank_cli LAYER cli
  SOURCES src/conventions.cpp src/generated_files.cpp
  HEADERS include/tank/cli/conventions.hpp include/tank/cli/generated_files.hpp
  PUBLIC tank::sys CLI11::CLI11)
