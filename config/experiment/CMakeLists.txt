# tank::experiment: what an experiment's runners share beyond its file (the
# reader is tank::config's): the schedule's playback, the same in simulated
# and in real time. Pure: no I/O, no clock, no allocation in a cycle.
tank_library(tank_experiment LAYER experiment
  SOURCES src/schedule_player.cpp
  HEADERS include/tank/experiment/schedule_player.hpp include/tank/experiment/outcome.hpp
          include/tank/experiment/fault_emulation.hpp
  PUBLIC tank::config)
