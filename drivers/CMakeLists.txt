# tank::drivers: the Driver interface, the CAN protocol and channel, the
# SocketCAN driver. Below hil/ (the sim driver and tank-plant build on it).
tank_library(tank_drivers LAYER drivers
  SOURCES src/can_protocol.cpp src/can_channel.cpp src/socketcan_driver.cpp
  HEADERS include/tank/drivers/driver.hpp include/tank/drivers/fault_injector.hpp
          include/tank/drivers/can_protocol.hpp include/tank/drivers/can_channel.hpp
          include/tank/drivers/socketcan_driver.hpp include/tank/drivers/babble_detector.hpp
  PUBLIC tank::control tank::config tank::sys
  PRIVATE PkgConfig::SOCKETCAN)
