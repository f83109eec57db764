// systemd's notify protocol through libsystemd (sd_notify): READY=1,
// STATUS=, WATCHDOG=1, STOPPING=1, RELOADING=1. Without NOTIFY_SOCKET every call is a
// no-op, so tankd runs the same outside systemd.
#pragma once

#include <cstdint>
#include <string>

namespace tank::daemon {

class Notifier {
 public:
  Notifier();
  bool enabled() const noexcept { return enabled_; }
  // Half of WATCHDOG_USEC when systemd asks for a watchdog, else 0.
  std::int64_t watchdog_interval_ns() const noexcept { return watchdog_interval_ns_; }

  void ready(const std::string& status);
  void status(const std::string& status);
  void watchdog();
  void stopping();
  // A reload begins: RELOADING=1 with MONOTONIC_USEC= (CLOCK_MONOTONIC in us,
  // as systemd wants it); reloaded(): READY=1 with STATUS= when it is done,
  // applied or rejected (the service runs either way).
  void reloading(std::int64_t monotonic_us);
  void reloaded(const std::string& status);

 private:
  void send(const std::string& message);
  bool enabled_{false};
  std::int64_t watchdog_interval_ns_{0};
};

}  // namespace tank::daemon
