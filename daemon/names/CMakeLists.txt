# tank-names (not installed): the names of the enumerations (safety states,
# control modes, law statuses, fault types, bus fault types, driver statuses,
# CAN bus states, the diagnosis's fault classes, sensor verdicts, pump-status
# modes and fault reactions) from their C++ tables, as the files the other languages
# read: config/names.json (embedded in tank-monitor's dashboard),
# hil/scripts/tank_names.py, the word lists of tankctl's completion and of
# the fuzz dictionaries. `cmake --build BUILD --target names-reference`
# rewrites them in the source tree; the ctest names.reference_up_to_date fails
# when they differ. Here, above drivers/, because the tables it reads reach
# up to tank::drivers.
tank_executable(tank-names SOURCES tank_names.cpp LIBS tank::drivers tank::config tank::control tank::cli CLI11::CLI11)
add_custom_target(names-reference
  COMMAND tank-names --write ${PROJECT_SOURCE_DIR}
  COMMENT "Regenerating config/names.json, hil/scripts/tank_names.py and the names blocks of tankctl's completion and the fuzz dictionaries"
  VERBATIM)
