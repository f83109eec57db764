# The fuzz targets' harness: the same entry functions for libFuzzer (make fuzz,
# TANK_BUILD_FUZZ=ON with clang) and for the corpus replay in the normal suite.
add_library(tank_fuzz_harness STATIC
  invariant.cpp config_checks.cpp fuzz_config.cpp fuzz_scenario.cpp fuzz_command.cpp fuzz_can.cpp)
target_include_directories(tank_fuzz_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tank_fuzz_harness PUBLIC tank::daemon tank::drivers tank::config PRIVATE tank_warnings)
target_compile_definitions(tank_fuzz_harness PRIVATE TANK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(TANK_BUILD_TESTS)
  tank_test(fuzz_corpus_tests SOURCES fuzz_corpus_test.cpp LIBS tank_fuzz_harness LABELS unit)
endif()

if(TANK_BUILD_FUZZ)
  foreach(target config scenario command can)
    add_executable(fuzz_${target} fuzz_entry.cpp)
    target_compile_definitions(fuzz_${target} PRIVATE TANK_FUZZ_ENTRY=${target}_one_input)
    target_link_libraries(fuzz_${target} PRIVATE tank_fuzz_harness tank_warnings)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
