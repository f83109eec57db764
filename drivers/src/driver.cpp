#include "tank/drivers/driver.hpp"

#include <string>

#include "tank/drivers/sim_driver.hpp"
#include "tank/drivers/socketcan_driver.hpp"

namespace tank::drivers {

const char* to_string(DriverStatus s) noexcept {
  switch (s) {
    case DriverStatus::ok: return "ok";
    case DriverStatus::no_new_sample: return "no_new_sample";
    case DriverStatus::unavailable: return "unavailable";
    case DriverStatus::io_error: return "io_error";
  }
  return "unknown";
}

std::unique_ptr<Driver> make_driver(const config::Config& config) {
  switch (config.driver.type) {
    case config::DriverType::sim: return std::make_unique<SimDriver>(config);
    case config::DriverType::socketcan: return std::make_unique<SocketCanDriver>(config);
  }
  throw DriverError("driver.type: unknown value " + std::to_string(static_cast<unsigned>(config.driver.type)));
}

}  // namespace tank::drivers
