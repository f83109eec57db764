cmake_minimum_required(VERSION 3.25)
project(tankd VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# The systemd units name /usr/bin and /etc/tankd: install there by default.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()

option(TANK_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TANK_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(TANK_BUILD_FUZZ "Build the libFuzzer targets (clang only; make fuzz)" OFF)
# Warnings are on for every build type; as errors only when asked (make and CI
# turn it on), so a user's plain build never breaks on a new compiler's warning.
option(TANK_WERROR "Treat warnings in the project's own code as errors" OFF)

# make fuzz: every library instrumented for libFuzzer's coverage feedback and
# checked by ASan + UBSan (any UB report aborts, so the fuzzer keeps the input).
if(TANK_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TANK_BUILD_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Every dependency is a Debian 12 package (see the Makefile's apt-get list).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(spdlog 1.10 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(SOCKETCAN REQUIRED IMPORTED_TARGET libsocketcan)

# Sanitizers on every target of ours (make test-asan / make test-tsan): e.g.
# -DTANK_SANITIZE=address,undefined or -DTANK_SANITIZE=thread.  UB is made fatal
# (-fno-sanitize-recover) so that a UBSan report fails the test that caused it.
set(TANK_SANITIZE "" CACHE STRING "Sanitizers for our targets: address,undefined | thread | empty for none")
if(TANK_SANITIZE)
  string(REPLACE "," ";" _tank_sanitizers "${TANK_SANITIZE}")
  foreach(_s IN LISTS _tank_sanitizers)
    if(NOT _s MATCHES "^(address|undefined|thread|leak)$")
      message(FATAL_ERROR "TANK_SANITIZE: unknown sanitizer '${_s}' in '${TANK_SANITIZE}' "
                          "(want a comma-separated list of address, undefined, thread, leak)")
    endif()
  endforeach()
  if("thread" IN_LIST _tank_sanitizers AND ("address" IN_LIST _tank_sanitizers OR "leak" IN_LIST _tank_sanitizers))
    message(FATAL_ERROR "TANK_SANITIZE: 'thread' cannot be combined with 'address' or 'leak' (${TANK_SANITIZE})")
  endif()
  add_compile_options(-fsanitize=${TANK_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${TANK_SANITIZE})
endif()

# Warnings on our code only (never on the packages' headers), errors under TANK_WERROR.
# GCC 12's -Wrestrict reports overlapping memcpy inside libstdc++'s own
# `const char* + std::string` once inlined at -O2 and above (GCC bug 105651,
# fixed in GCC 13); which call sites it hits changes with unrelated edits, so
# there it stays a warning, still printed, rather than an error.
add_library(tank_warnings INTERFACE)
target_compile_options(tank_warnings INTERFACE -Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wpedantic
                                               $<$<BOOL:${TANK_WERROR}>:-Werror>
                                               $<$<AND:$<BOOL:${TANK_WERROR}>,$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-error=restrict>)
# GCC's manual: the sanitizers raise the rate of false -Wmaybe-uninitialized
# (GCC 12 reports one inside libstdc++'s std::regex at -O1 under ASan); in a
# sanitized build it stays a warning, still printed.
if(TANK_SANITIZE AND TANK_WERROR AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(tank_warnings INTERFACE -Wno-error=maybe-uninitialized)
endif()

# The layers, lowest first: a library links and includes only libraries of
# lower layers (docs/architecture.md). Each library names its layer once, in
# its tank_library() call; tests/layering reads them from tank_layers.json,
# written below once every library is declared.
set(TANK_LAYERS control sys cli config experiment figures drivers plant simulation ipc monitor daemon)

# One helper per kind of target: tank_library, tank_executable (here),
# tank_test (tests/), tank_hil_test (hil/).
#
# tank_library(tank_x LAYER layer SOURCES ... HEADERS include/tank/... PUBLIC ... PRIVATE ...)
# A static library tank_x with its alias tank::x. Its public headers are a
# HEADERS file set below the folder's include/, so that each header has one
# owner (tests/layering checks includes against the owners).
function(tank_library name)
  cmake_parse_arguments(L "" "LAYER" "SOURCES;HEADERS;PUBLIC;PRIVATE" ${ARGN})
  if(NOT L_LAYER IN_LIST TANK_LAYERS)
    message(FATAL_ERROR "tank_library(${name}): LAYER '${L_LAYER}' is not one of TANK_LAYERS (${TANK_LAYERS})")
  endif()
  if(L_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "tank_library(${name}): unexpected arguments ${L_UNPARSED_ARGUMENTS}")
  endif()
  add_library(${name} STATIC ${L_SOURCES})
  string(REGEX REPLACE "^tank_" "" alias ${name})
  add_library(tank::${alias} ALIAS ${name})
  if(L_HEADERS)
    target_sources(${name} PUBLIC FILE_SET HEADERS BASE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/include FILES ${L_HEADERS})
  endif()
  target_link_libraries(${name} PUBLIC ${L_PUBLIC} PRIVATE ${L_PRIVATE} tank_warnings)
  target_compile_features(${name} PUBLIC cxx_std_20)
  set_property(GLOBAL APPEND PROPERTY TANK_LIBRARY_LAYERS "${name}=${L_LAYER}")
endfunction()

# tank_executable(name SOURCES ... LIBS ... [INSTALL] [MAN man/page.N ...])
# A program of ours; INSTALL puts it in bin/ and MAN its pages in their section.
function(tank_executable name)
  cmake_parse_arguments(E "INSTALL" "" "SOURCES;LIBS;MAN" ${ARGN})
  if(E_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "tank_executable(${name}): unexpected arguments ${E_UNPARSED_ARGUMENTS}")
  endif()
  add_executable(${name} ${E_SOURCES})
  target_link_libraries(${name} PRIVATE ${E_LIBS} tank_warnings)
  # The programs land in their top-level folder's build directory
  # (build/daemon/tankd, build/hil/tank-sim), where the scripts, the docs and
  # the tests look for them; the benches stay beside their sources.
  file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  string(REGEX MATCH "^[^/]+" top "${rel}")
  if(NOT top STREQUAL "tests")
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/${top})
  endif()
  if(E_INSTALL)
    install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
  foreach(page IN LISTS E_MAN)
    string(REGEX MATCH "[0-9]$" section "${page}")
    install(FILES ${PROJECT_SOURCE_DIR}/${page} DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section})
  endforeach()
endfunction()

file(WRITE ${CMAKE_BINARY_DIR}/.cmake/api/v1/query/codemodel-v2 "")

# tank_hil_test(NAME hil.x SCRIPT path [UML guest_timeout_s] TIMEOUT s [LABELS ...] ARGS ...)
# A hardware-in-the-loop test: SCRIPT with ARGS, inside User-Mode Linux
# (hil/uml/run-in-uml.sh, a real kernel CAN stack) when UML gives the guest's
# timeout. Labelled hil and run alone: UML's timing suffers under load.
function(tank_hil_test)
  cmake_parse_arguments(H "" "NAME;SCRIPT;UML;TIMEOUT" "ARGS;LABELS" ${ARGN})
  if(NOT H_NAME OR NOT H_SCRIPT OR NOT H_TIMEOUT OR H_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "tank_hil_test: NAME, SCRIPT and TIMEOUT are required (${ARGN})")
  endif()
  set(command ${H_SCRIPT} ${H_ARGS})
  if(H_UML)
    set(command ${PROJECT_SOURCE_DIR}/hil/uml/run-in-uml.sh --timeout ${H_UML} -- ${command})
  endif()
  add_test(NAME ${H_NAME} COMMAND ${command})
  set_tests_properties(${H_NAME} PROPERTIES LABELS "hil;${H_LABELS}" TIMEOUT ${H_TIMEOUT} RUN_SERIAL TRUE)
endfunction()

# Before the subdirectories, so that hil/ can register its HIL tests too.
if(TANK_BUILD_TESTS)
  enable_testing()
endif()

include(GNUInstallDirs)

# Lowest layer first; a layer never includes one above it (tests/layering).
add_subdirectory(control)
add_subdirectory(config)
add_subdirectory(drivers)
add_subdirectory(hil)
add_subdirectory(daemon)
add_subdirectory(systemd)  # install layout, unit checks

# Every library's layer, for tests/layering (the layers in order, then each
# library's).
get_property(_tank_library_layers GLOBAL PROPERTY TANK_LIBRARY_LAYERS)
set(_tank_layers_json "{\n  \"layers\": [")
set(_sep "")
foreach(_layer IN LISTS TANK_LAYERS)
  string(APPEND _tank_layers_json "${_sep}\"${_layer}\"")
  set(_sep ", ")
endforeach()
string(APPEND _tank_layers_json "],\n  \"libraries\": {")
set(_sep "")
foreach(_entry IN LISTS _tank_library_layers)
  string(REPLACE "=" ";" _pair "${_entry}")
  list(GET _pair 0 _lib)
  list(GET _pair 1 _layer)
  string(APPEND _tank_layers_json "${_sep}\n    \"${_lib}\": \"${_layer}\"")
  set(_sep ",")
endforeach()
string(APPEND _tank_layers_json "\n  }\n}\n")
file(WRITE ${CMAKE_BINARY_DIR}/tank_layers.json "${_tank_layers_json}")

# The documentation as the repository has it: README.md and docs/ (its links resolve there too).
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs PATTERN tools EXCLUDE)
include(packaging/package.cmake)  # make package: the .deb

if(TANK_BUILD_TESTS)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
# With the suite, tests/ adds tests/fuzz itself.
if(TANK_BUILD_FUZZ AND NOT TANK_BUILD_TESTS)
  add_subdirectory(tests/fuzz)
endif()
