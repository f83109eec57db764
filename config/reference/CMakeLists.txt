# tank-config-reference (not installed): docs/configuration.md's generated
# tables, man/tankd.json.5, config/tankd.schema.json and
# config/scenario.schema.json, from the key and fault tables.
# `cmake --build BUILD --target config-reference` rewrites them in the source
# tree; the ctest config.reference_up_to_date fails when they differ.
tank_executable(tank-config-reference SOURCES tank_config_reference.cpp LIBS tank::config CLI11::CLI11)
add_custom_target(config-reference
  COMMAND tank-config-reference --write ${PROJECT_SOURCE_DIR}
  COMMENT "Regenerating docs/configuration.md's tables, man/tankd.json.5, config/tankd.schema.json, config/scenario.schema.json"
  VERBATIM)
