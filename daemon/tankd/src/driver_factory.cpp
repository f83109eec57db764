#include "tank/daemon/driver_factory.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstring>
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

namespace {

// sockaddr_un for the abstract name `name`; `len` the address's length.
sockaddr_un abstract_address(const std::string& name, socklen_t& len) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  const std::size_t n = std::min(name.size(), sizeof a.sun_path - 1);
  std::memcpy(a.sun_path + 1, name.data(), n);  // sun_path[0] = 0: the abstract namespace
  len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + n);
  return a;
}

}  // namespace

std::optional<std::string> bus_lock_name(const config::Config& c) {
  switch (c.driver.type) {
    case config::DriverType::sim: return std::nullopt;
    case config::DriverType::socketcan: return "tankd/socketcan/" + c.driver.socketcan.interface;
  }
  return std::nullopt;
}

std::optional<pid_t> bus_lock_holder(const std::string& name) {
  sys::Fd s(::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!s) return std::nullopt;
  socklen_t len = 0;
  const sockaddr_un a = abstract_address(name, len);
  if (::connect(s.get(), reinterpret_cast<const sockaddr*>(&a), len) != 0) return std::nullopt;
  ucred cred{};
  socklen_t cl = sizeof cred;
  if (::getsockopt(s.get(), SOL_SOCKET, SO_PEERCRED, &cred, &cl) != 0 || cred.pid <= 0) return std::nullopt;
  return cred.pid;
}

BusLock::BusLock(const std::string& name, const std::string& what) {
  sys::Fd s(::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!s) throw BusLockError(what + ": cannot create the bus lock's socket: " + std::strerror(errno), false);
  socklen_t len = 0;
  const sockaddr_un a = abstract_address(name, len);
  if (::bind(s.get(), reinterpret_cast<const sockaddr*>(&a), len) != 0) {
    const int err = errno;
    if (err != EADDRINUSE) {
      throw BusLockError(what + ": cannot take the bus lock @" + name + ": " + std::strerror(err), false);
    }
    const std::optional<pid_t> holder = bus_lock_holder(name);
    throw BusLockError(what + ": another tankd commands this bus (" +
                           (holder ? "pid " + std::to_string(*holder) : std::string("holder unknown")) +
                           " holds the lock @" + name + "); one commander per bus: stop it first",
                       true);
  }
  if (::listen(s.get(), 8) != 0) {
    throw BusLockError(what + ": cannot listen on the bus lock @" + name + ": " + std::strerror(errno), false);
  }
  fd_ = std::move(s);
}

void BusLock::on_readable() noexcept {
  // A peer asking who holds the lock: it has read SO_PEERCRED by now.
  for (;;) {
    const int c = ::accept4(fd_.get(), nullptr, nullptr, SOCK_CLOEXEC);
    if (c < 0) return;
    ::close(c);
  }
}

}  // namespace tank::daemon
