# tank::plant: the simulated tank (eq. 40 with F and the transport delay), the
# fault schedule, the sensor model.
tank_library(tank_plant LAYER plant
  SOURCES src/plant.cpp
  HEADERS include/tank/hil/plant.hpp include/tank/hil/faults.hpp include/tank/hil/sensor_model.hpp
    include/tank/hil/pump_model.hpp
  PUBLIC tank::control tank::config)
