#include "tank/daemon/driver_factory.hpp"

#include <cmath>
#include <string>

#include "tank/config/can_bus.hpp"
#include "tank/hil/sim_driver.hpp"

namespace tank::daemon {

drivers::SocketCanParams socketcan_params_from(const config::Config& c) {
  const config::SocketCanConfig& s = c.driver.socketcan;
  drivers::SocketCanParams p;
  p.interface = s.interface;
  p.ids = drivers::can::CanIds{s.level_sensor_id, s.pump_command_id, s.pump_status_id};
  p.rcvbuf_bytes = s.rcvbuf_bytes;
  p.sndbuf_bytes = s.sndbuf_bytes;
  p.reattach_interval_ns = static_cast<std::int64_t>(s.reattach_interval_ms * 1e6);
  p.sensor_timeout_ns = static_cast<std::int64_t>(c.safety.sensor_timeout_ms * 1e6);
  p.max_rx_per_cycle = config::resolved_max_rx_per_cycle(c);
  p.babble.sensor_rate_hz = c.plant.sensor_rate_hz;
  p.babble.rate_factor = s.babble_rate_factor;
  p.babble.bound_cycles = s.babble_bound_cycles;
  p.pump_status = s.pump_status;
  return p;
}

std::unique_ptr<drivers::Driver> make_driver(const config::Config& c) {
  switch (c.driver.type) {
    case config::DriverType::sim: return std::make_unique<hil::SimDriver>(hil::sim_driver_params_from(c));
    case config::DriverType::socketcan: return std::make_unique<drivers::SocketCanDriver>(socketcan_params_from(c));
  }
  throw drivers::DriverError("driver.type: unknown value " + std::to_string(static_cast<unsigned>(c.driver.type)));
}

}  // namespace tank::daemon
