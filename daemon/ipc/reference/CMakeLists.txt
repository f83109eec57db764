# tank-telemetry-reference (not installed): config/telemetry.schema.json,
# docs/protocols.md's telemetry tables and docs/monitoring.md's metric table,
# from the telemetry field table.
# `cmake --build BUILD --target telemetry-reference` rewrites them in the
# source tree; the ctest telemetry.reference_up_to_date fails when they differ.
tank_executable(tank-telemetry-reference SOURCES tank_telemetry_reference.cpp LIBS tank::ipc tank::cli CLI11::CLI11)
add_custom_target(telemetry-reference
  COMMAND tank-telemetry-reference --write ${PROJECT_SOURCE_DIR}
  COMMENT "Regenerating config/telemetry.schema.json, docs/protocols.md's telemetry tables, docs/monitoring.md's metric table"
  VERBATIM)
