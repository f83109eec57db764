# The generated configuration reference (config/reference/tank_config_reference.cpp):
# the committed files equal the generator's output, the config and scenario
# schemas agree with the reader, and the man page is clean mdoc.
add_test(NAME config.reference_up_to_date
         COMMAND tank-config-reference --check ${PROJECT_SOURCE_DIR}
                 --regenerate-hint "cmake --build ${CMAKE_BINARY_DIR} --target config-reference")
# Debian's python3 (python3-jsonschema), not the first python3 on PATH.
add_test(NAME config.schema_agrees_with_reader
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/schema_test.py --source-dir ${PROJECT_SOURCE_DIR}
                 --tool $<TARGET_FILE:tank-config-reference>)
add_test(NAME config.man_page_lint
         COMMAND sh -c "command -v mandoc >/dev/null || { echo 'mandoc not found: apt-get install mandoc (make deps)'; exit 1; }; mandoc -T lint -W warning \"$0\""
                 ${PROJECT_SOURCE_DIR}/man/tankd.json.5)
set_tests_properties(config.reference_up_to_date config.schema_agrees_with_reader config.man_page_lint
                     PROPERTIES LABELS unit)
