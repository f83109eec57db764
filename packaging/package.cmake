# make package: a Debian package of the install layout (systemd/CMakeLists.txt)
# with CPack. Depends come from dpkg-shlibdeps on the binaries, plus systemd
# (the units, systemd-sysusers in postinst).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME tankd)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "real-time fault-tolerant level controller for the tank rig")
set(CPACK_PACKAGE_DESCRIPTION
    "tankd runs the tank rig's level control loop (nominal law plus additive FTC term, safety layer) under\n"
    "SCHED_FIFO, talks to the level sensor and pump over SocketCAN, publishes JSON telemetry and takes\n"
    "commands on Unix sockets in /run/tankd. Also: tankctl (client), tank-plant (the rig as a CAN node, for\n"
    "HIL PCs) and tank-sim (offline simulator), with hardened systemd units.")
set(CPACK_PACKAGE_CONTACT "tankd maintainers <tankd@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS systemd)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_LIST_DIR}/conffiles ${CMAKE_CURRENT_LIST_DIR}/postinst ${CMAKE_CURRENT_LIST_DIR}/prerm
    ${CMAKE_CURRENT_LIST_DIR}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
