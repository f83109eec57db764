# tank::sim_driver: the plant behind the Driver interface (driver.type "sim").
tank_library(tank_sim_driver LAYER simulation
  SOURCES src/sim_driver.cpp
  HEADERS include/tank/hil/sim_driver.hpp
  PUBLIC tank::plant tank::drivers)
