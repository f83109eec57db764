include(GoogleTest)

# Helpers shared by the suites (tests/support/): a temporary directory, and
# the allocation counter (an object library: it replaces malloc in the binary
# that links it, so only the binaries that count allocations take it).
add_library(tank_test_support STATIC support/temp_dir.cpp)
target_include_directories(tank_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(tank_test_support PRIVATE tank_warnings)
add_library(tank_test_alloc_counter OBJECT support/alloc_counter.cpp)
target_include_directories(tank_test_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(tank_test_alloc_counter PRIVATE tank_warnings)

# One GoogleTest binary. Parameterized tests keep the short names their
# generators give (NO_PRETTY_VALUES: ctest would otherwise append GetParam()).
function(tank_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} tank_test_support GTest::gtest GTest::gtest_main GTest::gmock
                                        tank_warnings)
  target_compile_definitions(${name} PRIVATE TANK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" DISCOVERY_TIMEOUT 30 NO_PRETTY_VALUES)
endfunction()

# A component's tests sit in tests/<component>/, the folder named like the
# component's own (docs/architecture.md, "Where tests live").
tank_test(control_tests
  SOURCES control/delay_line_test.cpp control/laws_test.cpp control/controller_property_test.cpp
          control/ring_test.cpp control/observer_test.cpp control/predictor_test.cpp
          control/fault_detector_test.cpp control/active_ftc_test.cpp control/safety_test.cpp
          control/name_table_test.cpp control/diagnosis_test.cpp control/supervisor_test.cpp
  LIBS tank::control LABELS unit)
# Its own binary: it counts the controller's allocations (tests/support's counter).
tank_test(control_alloc_tests
  SOURCES control/alloc_test.cpp
  LIBS tank::control tank_test_alloc_counter LABELS unit)
tank_test(config_tests
  SOURCES config/config_validation_test.cpp config/scenario_validation_test.cpp config/valid_documents_test.cpp
          config/keys_test.cpp config/experiment_validation_test.cpp
  LIBS tank::config LABELS unit)
tank_test(experiment_tests
  SOURCES experiment/schedule_player_test.cpp experiment/run_metrics_test.cpp experiment/run_folder_test.cpp
          experiment/run_compare_test.cpp experiment/fault_emulation_test.cpp experiment/run_figure_test.cpp
  LIBS tank::experiment tank::experiment_figures tank::sys tank_test_alloc_counter LABELS unit)
tank_test(cli_tests
  SOURCES cli/cli_conventions_test.cpp
  LIBS tank::cli LABELS unit)
tank_test(driver_tests
  SOURCES drivers/driver_status_test.cpp drivers/can_codec_test.cpp drivers/can_protocol_test.cpp
          drivers/can_property_test.cpp drivers/can_error_frame_test.cpp drivers/can_dbc_test.cpp
          drivers/babble_detector_test.cpp drivers/can_channel_test.cpp
  LIBS tank::drivers tank_test_alloc_counter LABELS unit)
# The simulated rig's components (hil/): plant, sim, sim_driver, can_plant.
tank_test(hil_tests
  SOURCES plant/plant_test.cpp plant/sensor_faults_test.cpp plant/pump_model_test.cpp sim/closed_loop_test.cpp
          sim/csv_test.cpp sim/twin_run_test.cpp sim_driver/sim_driver_test.cpp
          sim_driver/sim_driver_faults_test.cpp sim_driver/sim_driver_noise_test.cpp
          sim_driver/sim_driver_pump_status_test.cpp can_plant/can_plant_node_test.cpp
          can_plant/plant_state_file_test.cpp
  LIBS tank::sim tank::sim_driver tank::can_plant tank_test_alloc_counter LABELS unit)
# The active FTC law's goals in closed loop, in simulated time (tank::sim).
tank_test(active_ftc_tests
  SOURCES sim/active_ftc_closed_loop_test.cpp sim/staircase_goals_test.cpp
  LIBS tank::sim LABELS unit)
# tank::ipc: the line reader and client; the telemetry line and its field
# table; the generated reference's up-to-date check (tests/ipc/CMakeLists.txt).
tank_test(ipc_tests
  SOURCES ipc/line_reader_test.cpp ipc/telemetry_line_test.cpp ipc/telemetry_schema_test.cpp ipc/telemetry_fields_test.cpp
          ipc/telemetry_diagnosis_test.cpp
  LIBS tank::ipc LABELS unit)
target_compile_definitions(ipc_tests PRIVATE TANK_TELEMETRY_REFERENCE="$<TARGET_FILE:tank-telemetry-reference>")
add_dependencies(ipc_tests tank-telemetry-reference)
add_subdirectory(ipc)
tank_test(daemon_tests
  SOURCES tankd/spsc_ring_test.cpp tankd/telemetry_test.cpp tankd/telemetry_server_load_test.cpp tankd/command_test.cpp
          tankd/command_server_test.cpp tankd/command_auth_test.cpp tankd/loop_test.cpp
          tankd/driver_factory_test.cpp tankd/rate_limit_test.cpp tankd/journal_test.cpp tankd/acknowledge_test.cpp
          tankd/command_log_test.cpp tankd/experiment_loop_test.cpp tankd/experiment_command_test.cpp
  LIBS tank::daemon LABELS unit)
# The command log's test uses the daemon's private dispatcher.
target_include_directories(daemon_tests PRIVATE ${PROJECT_SOURCE_DIR}/daemon/tankd/src)
# Its own binary: it counts every allocation of the RT thread.
tank_test(rt_alloc_tests
  SOURCES tankd/alloc_test.cpp
  LIBS tank::daemon tank_test_alloc_counter LABELS unit)
# tankctl's formatting of what it shows and its experiment record; the tests include tankctl's format.cpp
# and experiment_record.cpp
# (tankctl is a program, not a library, and a source belongs to one target).
tank_test(tankctl_tests
  SOURCES tankctl/format_test.cpp tankctl/experiment_record_test.cpp
  LIBS tank::ipc tank::experiment LABELS unit)
target_include_directories(tankctl_tests PRIVATE ${PROJECT_SOURCE_DIR}/daemon/tankctl/src)
# tankd, tankctl, tank-sim, tank-plant and tank-monitor as processes.
tank_test(tankd_process_tests
  SOURCES tankd/cli_process_test.cpp tankd/tankd_process_test.cpp tankd/tankctl_process_test.cpp
          tankd/config_agreement_process_test.cpp tankctl/experiment_process_test.cpp
  LIBS tank::daemon LABELS unit)
target_include_directories(tankd_process_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tankd)
target_compile_definitions(tankd_process_tests PRIVATE TANKD_BINARY="$<TARGET_FILE:tankd>"
                                                       TANKCTL_BINARY="$<TARGET_FILE:tankctl>"
                                                       TANK_SIM_BINARY="$<TARGET_FILE:tank-sim>"
                                                       TANK_PLANT_BINARY="$<TARGET_FILE:tank-plant>"
                                                       TANK_MONITOR_BINARY="$<TARGET_FILE:tank-monitor>")
add_dependencies(tankd_process_tests tankd tankctl tank-sim tank-plant tank-monitor)

# tank-monitor: the library's parts, then the daemon against tankd, Prometheus,
# promtool and a headless Chromium (tests/monitor/CMakeLists.txt).
add_subdirectory(monitor)

# The layers point one way: no library includes a header of a library above
# it, and no two top-level folders include each other.
add_test(NAME layering.includes_point_down
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layers.py ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
add_test(NAME layering.check_catches_upward_includes_and_folder_cycles
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layers.py --self-test ${CMAKE_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR})
# Both read CMake's file-API reply, and on a fresh build directory the first
# one to run regenerates it: the lock keeps the other from reading it half-written.
set_tests_properties(layering.includes_point_down layering.check_catches_upward_includes_and_folder_cycles
                     PROPERTIES LABELS unit RESOURCE_LOCK cmake_file_api_reply)

if(TANK_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
add_subdirectory(fuzz)
add_subdirectory(config)  # the generated configuration reference
add_subdirectory(names)   # the generated names files, and no hand-kept list of the names

# Documentation checks (tests/docs/, standard-library Python): every relative link and #anchor of README.md and
# docs/ resolves.
add_test(NAME docs.links_resolve COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/docs/check_links.py
                                         --root ${PROJECT_SOURCE_DIR})
# README.md's sentence on CI names what .ci/run runs (and the check catches a drifted one).
add_test(NAME docs.readme_ci_matches_ci_run COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/docs/check_ci_sentence.py
                                                   --root ${PROJECT_SOURCE_DIR})
add_test(NAME docs.readme_ci_check_catches_drift
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/docs/check_ci_sentence.py --self-test --root ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.links_resolve docs.readme_ci_matches_ci_run docs.readme_ci_check_catches_drift
                     PROPERTIES LABELS unit)

# Man pages and the bash completion, on the install tree of systemd.stage_install (build/stage): a page for every
# installed binary, lint-clean, naming every option and command the binary's --help lists; the completion loads,
# completes `tankctl s` to `setpoint status` and offers every command and option of tankctl --help-all.
add_test(NAME man.pages_installed_lint_clean_and_complete
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/man/check_man.py pages ${CMAKE_BINARY_DIR}/stage)
add_test(NAME man.tankctl_bash_completion
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/man/check_man.py completion ${CMAKE_BINARY_DIR}/stage)
set_tests_properties(man.pages_installed_lint_clean_and_complete man.tankctl_bash_completion
                     PROPERTIES LABELS unit FIXTURES_REQUIRED tank_stage)

# GCC 12 under -fsanitize reports std::regex's own state object in <regex>
# (regex_automaton.h) as maybe-uninitialized in the two files that use
# std::regex. GCC's manual (Instrumentation Options) warns that sanitizers
# raise the rate of false positives of -Wmaybe-uninitialized; the plain builds
# keep the warning for these files too.
if(TANK_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(tankd/tankd_process_test.cpp tankd/tankctl_process_test.cpp
                              PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
