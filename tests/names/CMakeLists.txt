# The enumerations' names (daemon/names/tank_names.cpp): the committed
# generated files equal what the C++ tables give, and no list of the names is
# kept by hand anywhere else in the tree (tests/names/check_names.py, whose
# self-test plants each kind of list and checks that it is reported).
add_test(NAME names.reference_up_to_date
         COMMAND tank-names --check ${PROJECT_SOURCE_DIR}
                 --regenerate-hint "cmake --build ${CMAKE_BINARY_DIR} --target names-reference")
add_test(NAME names.no_hand_kept_lists
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_names.py --source-dir ${PROJECT_SOURCE_DIR})
add_test(NAME names.check_catches_hand_kept_lists
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_names.py --self-test
                 --source-dir ${PROJECT_SOURCE_DIR})
set_tests_properties(names.reference_up_to_date names.no_hand_kept_lists names.check_catches_hand_kept_lists
                     PROPERTIES LABELS unit)
