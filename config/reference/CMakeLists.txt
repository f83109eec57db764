# tank-config-reference (not installed): docs/configuration.md's generated
# tables, man/tankd.json.5, config/tankd.schema.json,
# config/scenario.schema.json and config/experiment.schema.json, from the key
# and fault tables.
# `cmake --build BUILD --target config-reference` rewrites them in the source
# tree; the ctest config.reference_up_to_date fails when they differ.
# One writer per generated file (markdown.cpp, man_page.cpp, schema.cpp) over
# the tables' text (text.cpp); tank_config_reference.cpp is the command line.
tank_executable(tank-config-reference
  SOURCES tank_config_reference.cpp text.cpp markdown.cpp man_page.cpp schema.cpp
  LIBS tank::config tank::cli CLI11::CLI11)
add_custom_target(config-reference
  COMMAND tank-config-reference --write ${PROJECT_SOURCE_DIR}
  COMMENT "Regenerating docs/configuration.md's tables, man/tankd.json.5, config/tankd.schema.json, config/scenario.schema.json, config/experiment.schema.json"
  VERBATIM)
