# The generated telemetry reference (daemon/ipc/reference): the committed
# config/telemetry.schema.json and docs/protocols.md's telemetry tables equal
# what the field table gives.
add_test(NAME telemetry.reference_up_to_date
         COMMAND tank-telemetry-reference --check ${PROJECT_SOURCE_DIR}
                 --regenerate-hint "cmake --build ${CMAKE_BINARY_DIR} --target telemetry-reference")
set_tests_properties(telemetry.reference_up_to_date PROPERTIES LABELS unit)
