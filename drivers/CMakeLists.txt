add_library(tank_drivers STATIC src/driver.cpp src/sim_driver.cpp src/can_protocol.cpp src/socketcan_driver.cpp src/can_socket.cpp)
add_library(tank::drivers ALIAS tank_drivers)
target_include_directories(tank_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tank_drivers PUBLIC tank::control tank::config tank::hil PRIVATE PkgConfig::SOCKETCAN tank_warnings)
