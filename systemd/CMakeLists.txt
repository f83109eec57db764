# The install layout (cmake --install, make package) and the checks of the
# systemd units. The unit files name /usr/bin and /etc/tankd literally, so the
# project installs under /usr by default (see the top CMakeLists.txt).
if(NOT CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  message(WARNING "CMAKE_INSTALL_PREFIX is ${CMAKE_INSTALL_PREFIX}: the systemd units still run /usr/bin/tankd "
                  "and read /etc/tankd/tankd.json")
endif()

set(TANK_UNITS tankd.service tank-plant.service tank-monitor.service)
set(TANK_NETWORKD_FILES 80-tankd-vcan0.netdev 80-tankd-vcan0.network)

# Where this system's systemd looks for units and their companions: its own
# pkg-config file says (Debian 12: /lib/systemd/system, /usr/lib/sysusers.d, ...).
function(tank_systemd_dir var pc_variable fallback doc)
  pkg_get_variable(_dir systemd ${pc_variable})
  if(NOT _dir)
    set(_dir ${fallback})
  endif()
  set(${var} "${_dir}" CACHE PATH "${doc}")
endfunction()
tank_systemd_dir(TANK_SYSTEMD_UNIT_DIR systemdsystemunitdir /lib/systemd/system "systemd system units")
tank_systemd_dir(TANK_SYSTEMD_UTIL_DIR systemdutildir /lib/systemd "systemd's own folder (network/ below it)")
tank_systemd_dir(TANK_SYSUSERS_DIR sysusersdir /usr/lib/sysusers.d "sysusers.d")
tank_systemd_dir(TANK_MODULES_LOAD_DIR modulesloaddir /usr/lib/modules-load.d "modules-load.d")

install(FILES ${TANK_UNITS} DESTINATION ${TANK_SYSTEMD_UNIT_DIR})
install(FILES ${TANK_NETWORKD_FILES} DESTINATION ${TANK_SYSTEMD_UTIL_DIR}/network)
install(FILES sysusers-tankd.conf DESTINATION ${TANK_SYSUSERS_DIR} RENAME tankd.conf)
install(FILES sysusers-tank-monitor.conf DESTINATION ${TANK_SYSUSERS_DIR} RENAME tank-monitor.conf)
install(FILES modules-load-tankd.conf DESTINATION ${TANK_MODULES_LOAD_DIR} RENAME tankd.conf)
install(FILES 80-can0.network DESTINATION ${CMAKE_INSTALL_DATADIR}/tankd/examples)

if(TANK_BUILD_TESTS)
  set(stage ${CMAKE_BINARY_DIR}/stage)
  # The install tree the unit checks run the binaries of (DESTDIR=build/stage).
  add_test(NAME systemd.stage_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/stage-install.sh ${CMAKE_BINARY_DIR} ${stage}
                                               ${TANK_SYSTEMD_UNIT_DIR} ${TANK_SYSTEMD_UTIL_DIR}/network
                                               ${TANK_SYSUSERS_DIR} ${TANK_MODULES_LOAD_DIR})
  set_tests_properties(systemd.stage_install PROPERTIES FIXTURES_SETUP tank_stage LABELS "unit;systemd")

  set(units)
  foreach(u IN LISTS TANK_UNITS)
    list(APPEND units ${CMAKE_CURRENT_SOURCE_DIR}/${u})
  endforeach()
  add_test(NAME systemd.verify_units COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/verify-units.sh ${stage} ${units})
  add_test(NAME systemd.verify_rejects_broken_units
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/verify-rejects-broken.sh ${stage} ${CMAKE_CURRENT_SOURCE_DIR})
  # Goal: 1.3 (systemd-analyze prints the exposure in tenths: threshold 13).
  add_test(NAME systemd.security_tankd
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/security.sh 13 ${CMAKE_CURRENT_SOURCE_DIR}/tankd.service)
  add_test(NAME systemd.security_tank_plant
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/security.sh 10 ${CMAKE_CURRENT_SOURCE_DIR}/tank-plant.service)
  # tank-monitor: at most 2.0 is required; the unit scores 0.9 (systemd 252), so the threshold holds it there
  # (docs/monitoring.md#the-service).
  add_test(NAME systemd.security_tank_monitor
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/security.sh 10 ${CMAKE_CURRENT_SOURCE_DIR}/tank-monitor.service)
  add_test(NAME systemd.sysusers_creates_tank_monitor
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/sysusers.sh ${CMAKE_CURRENT_SOURCE_DIR}/sysusers-tank-monitor.conf
                   tank-monitor)
  set_tests_properties(systemd.security_tank_monitor systemd.sysusers_creates_tank_monitor PROPERTIES LABELS "unit;systemd")
  add_test(NAME systemd.security_rejects_weak_unit
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/security.sh --expect-fail 13
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests/broken/weak.service)
  add_test(NAME systemd.networkd_keys
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/networkd-keys.sh
                   ${CMAKE_CURRENT_SOURCE_DIR}/80-tankd-vcan0.netdev ${CMAKE_CURRENT_SOURCE_DIR}/80-tankd-vcan0.network
                   ${CMAKE_CURRENT_SOURCE_DIR}/80-can0.network)
  add_test(NAME systemd.networkd_keys_rejects_unknown
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/networkd-keys.sh --expect-fail
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests/broken/80-typo.network)
  add_test(NAME systemd.sysusers_creates_tankd
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/sysusers.sh ${CMAKE_CURRENT_SOURCE_DIR}/sysusers-tankd.conf)
  add_test(NAME systemd.rig_config_is_valid COMMAND tankd --check-config --config ${PROJECT_SOURCE_DIR}/config/tankd-rig.json)
  # Every system call of a real SocketCAN run (in UML, under strace) is allowed by tankd.service's filter.
  tank_hil_test(NAME hil.tankd_syscalls_allowed_by_unit SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/tests/tankd-syscalls.sh
                UML 180 TIMEOUT 240 LABELS systemd
                ARGS $<TARGET_FILE:tankd> $<TARGET_FILE:tankctl> ${CMAKE_CURRENT_SOURCE_DIR}/tankd.service
                     ${PROJECT_SOURCE_DIR}/hil/tests/frame_sender.py)
  set_tests_properties(systemd.verify_units systemd.verify_rejects_broken_units PROPERTIES FIXTURES_REQUIRED tank_stage)
  set_tests_properties(systemd.verify_units systemd.verify_rejects_broken_units systemd.security_tankd
                       systemd.security_tank_plant systemd.security_rejects_weak_unit systemd.networkd_keys
                       systemd.networkd_keys_rejects_unknown systemd.sysusers_creates_tankd systemd.rig_config_is_valid
                       PROPERTIES LABELS "unit;systemd")
endif()
