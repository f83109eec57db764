# tank::sim: the closed loop in simulated time, its metrics and CSV; tank-sim
# runs it faster than real time.
tank_library(tank_sim LAYER simulation
  SOURCES src/simulator.cpp src/csv.cpp src/twin_run.cpp
  HEADERS include/tank/hil/simulator.hpp include/tank/hil/csv.hpp include/tank/hil/twin_run.hpp
  PUBLIC tank::plant tank::experiment
  PRIVATE tank::experiment_figures tank::sys)
tank_executable(tank-sim SOURCES src/tank_sim_main.cpp
  LIBS tank::sim tank::sys tank::cli nlohmann_json::nlohmann_json INSTALL MAN man/tank-sim.1)
