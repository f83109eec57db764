# tank::cli: the command-line conventions of every binary (--help, --version,
# usage errors naming what is valid, exit 2), on CLI11.
tank_library(tank_cli LAYER cli
  SOURCES src/conventions.cpp
  HEADERS include/tank/cli/conventions.hpp
  PUBLIC tank::sys CLI11::CLI11)
