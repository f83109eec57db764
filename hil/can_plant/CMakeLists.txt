# tank::can_plant: the plant as a CAN node; tank-plant runs it (the rig for
# the HIL tests, and tank-plant.service).
tank_library(tank_can_plant LAYER simulation
  SOURCES src/can_plant_node.cpp src/plant_state_file.cpp
  HEADERS include/tank/hil/can_plant_node.hpp include/tank/hil/plant_state_file.hpp
  PUBLIC tank::plant tank::drivers
  PRIVATE tank::sys nlohmann_json::nlohmann_json)
tank_executable(tank-plant SOURCES src/tank_plant_main.cpp
  LIBS tank::can_plant tank::sys tank::cli INSTALL MAN man/tank-plant.1)
