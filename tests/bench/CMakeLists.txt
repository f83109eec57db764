tank_executable(tank_bench SOURCES control_bench.cpp daemon_bench.cpp
  LIBS tank::sim tank::daemon benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(tank_bench PRIVATE TANK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The telemetry client load generator of make bench-telemetry / bench-rt.
tank_executable(telemetry_load SOURCES telemetry_load.cpp LIBS Threads::Threads)
