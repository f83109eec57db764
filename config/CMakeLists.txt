# What every program shares to start: its process basics (sys/), its command
# line (cli/), and its configuration: the key table, the reader and the plain
# specs of tank::config (here), with the generated reference (reference/).
add_subdirectory(sys)
add_subdirectory(cli)

tank_library(tank_config LAYER config
  SOURCES src/config.cpp src/json_reader.cpp src/keys.cpp src/config_rules.cpp src/scenario_keys.cpp
          src/fault_table.cpp src/supervision.cpp
  HEADERS include/tank/config/range.hpp include/tank/config/faults.hpp include/tank/config/config.hpp
          include/tank/config/json_reader.hpp include/tank/config/keys.hpp include/tank/config/fault_table.hpp
          include/tank/config/can_bus.hpp include/tank/config/supervision.hpp
          include/tank/config/experiment.hpp
  PUBLIC tank::control nlohmann_json::nlohmann_json)

add_subdirectory(reference)
add_subdirectory(experiment)

# The rig's configuration (SocketCAN on can0): a conffile in the .deb. The
# sim, demo and reference files go to /usr/share/tankd with the DBC, schemas,
# scenarios and experiments.
install(FILES tankd-rig.json DESTINATION /etc/tankd RENAME tankd.json)
install(FILES tank.dbc telemetry.schema.json tankd.schema.json scenario.schema.json experiment.schema.json
              tankd.json tankd-demo.json
        DESTINATION ${CMAKE_INSTALL_DATADIR}/tankd)
# tankd.json(5), generated from the key table like the docs' reference.
install(FILES ${PROJECT_SOURCE_DIR}/man/tankd.json.5 DESTINATION ${CMAKE_INSTALL_MANDIR}/man5)
install(DIRECTORY scenarios experiments DESTINATION ${CMAKE_INSTALL_DATADIR}/tankd)
# tank-monitor's alert rules and an example scrape config for N rigs (docs/monitoring.md).
install(FILES prometheus/tankd-alerts.yml prometheus/prometheus-rigs.yml DESTINATION ${CMAKE_INSTALL_DATADIR}/tankd/prometheus)
