// tankd's drivers from its configuration: the one place that maps the config
// file's keys onto each driver's own parameters.
#pragma once

#include <memory>

#include "tank/config/config.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/drivers/socketcan_driver.hpp"

namespace tank::daemon {

// driver.socketcan.*, with the LevelSensor timeout from safety.sensor_timeout_ms.
drivers::SocketCanParams socketcan_params_from(const config::Config& c);

// The driver named by driver.type (not yet configured). Throws
// drivers::DriverError for an unknown type.
std::unique_ptr<drivers::Driver> make_driver(const config::Config& c);

}  // namespace tank::daemon
