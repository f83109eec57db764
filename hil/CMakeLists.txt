add_library(tank_hil STATIC src/plant.cpp src/simulator.cpp src/csv.cpp)
add_library(tank::hil ALIAS tank_hil)
target_include_directories(tank_hil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tank_hil PUBLIC tank::control tank::config PRIVATE tank_warnings)

add_executable(tank-sim src/tank_sim_main.cpp)
target_link_libraries(tank-sim PRIVATE tank::hil CLI11::CLI11 nlohmann_json::nlohmann_json tank_warnings)
add_test(NAME hil.uml_vcan_smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/uml/run-in-uml.sh --timeout 120 -- ${CMAKE_CURRENT_SOURCE_DIR}/uml/smoke-test.sh)
set_tests_properties(hil.uml_vcan_smoke PROPERTIES LABELS hil TIMEOUT 180)

# tankd's SocketCAN driver against a stand-in sensor on vcan0 (needs tankd and tankctl built).
add_test(NAME hil.socketcan_driver_smoke
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/uml/run-in-uml.sh --timeout 120 --
                 ${CMAKE_CURRENT_SOURCE_DIR}/tests/driver_smoke.sh $<TARGET_FILE:tankd> $<TARGET_FILE:tankctl>)
set_tests_properties(hil.socketcan_driver_smoke PROPERTIES LABELS hil TIMEOUT 180)
