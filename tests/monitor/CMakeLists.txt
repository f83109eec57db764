# tank-monitor's tests (docs/testing.md, "tank-monitor"). The library's parts
# in GoogleTest; the daemon as a process against tankd on the sim plant, a
# real Prometheus and promtool (Debian's prometheus) and a headless Chromium
# (chromium, chromium-driver, python3-selenium), all on loopback, every wait
# bounded. The scripts take the build directory and run with /usr/bin/python3.
tank_test(monitor_tests SOURCES monitor_test.cpp event_hub_test.cpp LIBS tank::monitor LABELS unit)

set(here ${CMAKE_CURRENT_SOURCE_DIR})
add_test(NAME monitor.alert_rules_valid COMMAND promtool check rules ${PROJECT_SOURCE_DIR}/config/prometheus/tankd-alerts.yml)
add_test(NAME monitor.alert_rules_unit_tests COMMAND promtool test rules ${here}/tankd-alerts.test.yml)
add_test(NAME monitor.example_scrape_config_valid COMMAND ${here}/check_example_config.sh ${PROJECT_SOURCE_DIR})
add_test(NAME monitor.process COMMAND /usr/bin/python3 ${here}/test_process.py ${CMAKE_BINARY_DIR})
add_test(NAME monitor.prometheus_scrapes COMMAND /usr/bin/python3 ${here}/test_prometheus.py ${CMAKE_BINARY_DIR})
# Under a sanitizer the process's RSS is mostly the runtime's (ASan's quarantine alone may hold 256 MiB of freed
# memory): the test then reports the RSS without holding it to the bound, and says so.
set(sanitized "")
if(TANK_SANITIZE)
  set(sanitized --sanitized)
endif()
add_test(NAME monitor.http_limits COMMAND /usr/bin/python3 ${here}/test_http_limits.py ${CMAKE_BINARY_DIR} ${sanitized})
add_test(NAME monitor.http_slow_clients COMMAND /usr/bin/python3 ${here}/test_http_slow_clients.py ${CMAKE_BINARY_DIR})
add_test(NAME monitor.dashboard_in_chromium
         COMMAND /usr/bin/python3 ${here}/test_dashboard.py ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/figures/dashboard.png)
set_tests_properties(monitor.alert_rules_valid monitor.alert_rules_unit_tests monitor.example_scrape_config_valid
                     PROPERTIES LABELS "unit;monitor")
set_tests_properties(monitor.process monitor.prometheus_scrapes monitor.http_slow_clients
                     PROPERTIES LABELS "unit;monitor" TIMEOUT 180)
# Hundreds of connections and a browser: alone, so that the machine's load is theirs.
set_tests_properties(monitor.http_limits monitor.dashboard_in_chromium
                     PROPERTIES LABELS "unit;monitor" TIMEOUT 240 RUN_SERIAL TRUE)
