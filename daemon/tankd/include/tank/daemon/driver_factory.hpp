// tankd's drivers from its configuration: the one place that maps the config
// file's keys onto each driver's own parameters.
#pragma once

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <sys/types.h>

#include "tank/config/config.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/drivers/socketcan_driver.hpp"
#include "tank/sys/fd.hpp"

namespace tank::daemon {

// driver.socketcan.*, with the LevelSensor timeout from safety.sensor_timeout_ms.
drivers::SocketCanParams socketcan_params_from(const config::Config& c);

// The driver named by driver.type (not yet configured). Throws
// drivers::DriverError for an unknown type.
std::unique_ptr<drivers::Driver> make_driver(const config::Config& c);

// --- One commander per bus ------------------------------------------------------
//
// tankd commands a pump over a bus no other tankd may command too: a second
// commander on the same interface would fight the first one for the pump. The
// lock is an abstract-namespace Unix socket named for the interface
// ("\0tankd/socketcan/<interface>"), bound and listening for as long as tankd
// runs: the kernel releases it when the process dies (a SIGKILL leaves nothing
// stale behind), and, like the interface's name, it is scoped to the network
// namespace. Another tankd that tries to bind it gets EADDRINUSE, connects to
// it and reads the holder's pid from SO_PEERCRED. Not per runtime directory:
// two tankd with different --runtime-dir on one bus are what it prevents. The
// sim driver's plant lives in its own process, so it shares nothing and takes
// no lock.

class BusLockError : public std::runtime_error {
 public:
  BusLockError(const std::string& what, bool held) : std::runtime_error(what), held_(held) {}
  // True when another process holds the lock (exit 73); false for another failure.
  bool held() const noexcept { return held_; }

 private:
  bool held_;
};

// The lock's abstract name (without the leading NUL) for `c`, or nullopt when its driver takes none.
std::optional<std::string> bus_lock_name(const config::Config& c);

class BusLock {
 public:
  BusLock() = default;
  // Takes the lock `name`. Throws BusLockError naming `what` (e.g. the
  // interface) and the holder's pid when it is known.
  BusLock(const std::string& name, const std::string& what);
  BusLock(BusLock&&) noexcept = default;
  BusLock& operator=(BusLock&&) noexcept = default;
  // The listening socket (-1 without a lock): the I/O loop polls it and calls
  // on_readable(), so that probing peers never fill its backlog.
  int fd() const noexcept { return fd_.get(); }
  void on_readable() noexcept;

 private:
  sys::Fd fd_;
};

// Who holds the lock `name` (its pid), if anyone is known to.
std::optional<pid_t> bus_lock_holder(const std::string& name);

}  // namespace tank::daemon
