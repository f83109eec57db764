# The simulated rig, lowest first:
#   plant/       tank::plant       physics (eq. 40 with tau and faults), fault schedule, sensor model
#   sim/         tank::sim         the closed loop in simulated time, metrics, CSV; tank-sim
#   sim_driver/  tank::sim_driver  the plant behind the Driver interface (driver.type "sim")
#   can_plant/   tank::can_plant   the plant as a CAN node; tank-plant
# and the hardware-in-the-loop tests (tests/, uml/), with the demo's scripts (scripts/).
add_subdirectory(plant)
add_subdirectory(sim)
add_subdirectory(sim_driver)
add_subdirectory(can_plant)

set(here ${CMAKE_CURRENT_SOURCE_DIR})
tank_hil_test(NAME hil.uml_vcan_smoke SCRIPT ${here}/uml/smoke-test.sh UML 120 TIMEOUT 180)

# tankd's SocketCAN driver against a stand-in sensor on vcan0 (needs tankd and tankctl built).
tank_hil_test(NAME hil.socketcan_driver_smoke SCRIPT ${here}/tests/driver_smoke.sh UML 120 TIMEOUT 180
              ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tankctl>)

# tank-plant on vcan0: LevelSensor rate/CRC, pump start and pump timeout.
tank_hil_test(NAME hil.uml_plant_smoke SCRIPT ${here}/tests/plant_smoke.sh UML 120 TIMEOUT 180
              ARGS $<TARGET_FILE:tank-plant> ${PROJECT_SOURCE_DIR}/config/tankd.json)

# The paper's fault scenario, compressed to 40 s, on tankd (SocketCAN) vs tank-plant at 100 Hz in real
# time, under both laws; the bus log of the FTC run is decoded with the DBC and compared with telemetry.
tank_hil_test(NAME hil.scenario_nominal_vs_ftc SCRIPT ${here}/tests/hil_scenario.sh UML 240 TIMEOUT 300
              ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tank-plant> $<TARGET_FILE:tankctl>
                   ${CMAKE_BINARY_DIR}/hil-out/scenario)

# A plant with a 2 s pipe dead time (scenario hil-loe30-leak-transport2s, 70 s, fault 20-30 s) under the
# three laws in one UML boot; then tank-sim on the host with the same config and scenario. Asserts
# active_ftc's max|e| below both other laws', no limit cycle, and agreement with tank-sim within a tolerance
# derived from the loop's latency (docs/testing.md). About 4 minutes a run; a void run (host too loaded) is
# made again, up to three runs. The script boots UML itself, once per run.
tank_hil_test(NAME hil.active_ftc_transport2s SCRIPT ${here}/tests/active_ftc_transport.sh TIMEOUT 1200
              ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tank-plant> $<TARGET_FILE:tankctl> $<TARGET_FILE:tank-sim>
                   ${CMAKE_BINARY_DIR}/hil-out/active-ftc-transport2s)

# The fault matrix: each bus, node and interface fault with its expected reaction and deadline.
tank_hil_test(NAME hil.fault_matrix SCRIPT ${here}/tests/fault_matrix.sh UML 300 TIMEOUT 360
              ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tank-plant> $<TARGET_FILE:tankctl>
                   ${CMAKE_BINARY_DIR}/hil-out/fault-matrix)

# Stalls of tankd (SIGSTOP 1.5 s and 4 s) holding the setpoint, then SIGABRT: no false alarm, overshoot and
# settling of the true level, the last gasp's flow 0 on the bus (hil/tests/stall_check.py).
tank_hil_test(NAME hil.stall SCRIPT ${here}/tests/stall.sh UML 150 TIMEOUT 210
              ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tank-plant> $<TARGET_FILE:tankctl>
                   ${CMAKE_BINARY_DIR}/hil-out/stall)

# A babbling node: one and then two cangen flooders on the level sensor's ID while tank-plant sends good
# samples; the cycle's compute time and overruns against the quiet phase, the babbling report, the safe
# pump, the recovery (hil/tests/babbling_node_check.py).
tank_hil_test(NAME hil.babbling_node SCRIPT ${here}/tests/babbling_node.sh UML 240 TIMEOUT 300
              ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tank-plant> $<TARGET_FILE:tankctl>
                   ${CMAKE_BINARY_DIR}/hil-out/babbling-node)

# The diagnosis matrix: a level sensor that sticks, jumps to 0 or drifts low, a pump that dies or sticks,
# each in its own run against tank-plant with PumpStatus; the class, the state, the flow told to the pump and
# the true level (hil/tests/diagnosis_check.py).
tank_hil_test(NAME hil.diagnosis_matrix SCRIPT ${here}/tests/diagnosis_matrix.sh UML 420 TIMEOUT 540
              ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tank-plant> $<TARGET_FILE:tankctl>
                   ${CMAKE_BINARY_DIR}/hil-out/diagnosis-matrix)

# The chaos suite, short and with a fixed seed (make chaos runs ROUNDS with any SEED): 14 rounds, each of the
# seven events twice (tankd SIGKILL, SIGSTOP, SIGTERM, CPU starvation; a CLOCK_REALTIME step; a tank-plant
# restart; vcan0 down and up), the invariants judged from tank-plant's log and telemetry
# (hil/tests/chaos_check.py).
# chaos.sh's own argument checks, on the host (nothing starts).
add_test(NAME hil.chaos_refuses_bad_arguments COMMAND bash ${here}/tests/chaos_arguments.sh)
set_tests_properties(hil.chaos_refuses_bad_arguments PROPERTIES LABELS unit TIMEOUT 60)
tank_hil_test(NAME hil.chaos SCRIPT ${here}/tests/chaos.sh UML 300 TIMEOUT 360
              ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tank-plant> $<TARGET_FILE:tankctl>
                   ${CMAKE_BINARY_DIR}/hil-out/chaos 14 1)

# The systemd boot test: systemd 252 as PID 1 in UML over an overlay root with the install tree
# (cmake --install of this build) in the upper layer; networkd makes vcan0, tank-plant.service and
# tankd.service start, a checker unit exercises watchdog, restart, reload, stop and socket access;
# the results are judged on the host (hil/uml/systemd-boot/check_results.py). It boots UML itself.
tank_hil_test(NAME hil.systemd_boot SCRIPT ${here}/uml/systemd-boot/boot-test.sh TIMEOUT 420
              ARGS --build ${CMAKE_BINARY_DIR} --timeout 300 --out ${CMAKE_BINARY_DIR}/hil-out/systemd-boot)
