#include "tank/daemon/notify.hpp"

#include <systemd/sd-daemon.h>

#include <cstdlib>

#include <spdlog/spdlog.h>

namespace tank::daemon {

Notifier::Notifier() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  enabled_ = socket != nullptr && socket[0] != '\0';
  std::uint64_t usec = 0;
  if (::sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
    watchdog_interval_ns_ = static_cast<std::int64_t>(usec) * 1000 / 2;
  }
}

void Notifier::send(const std::string& message) {
  if (!enabled_) return;
  const int rc = ::sd_notify(0, message.c_str());
  if (rc < 0) spdlog::warn("sd_notify failed: {}", rc);
}

void Notifier::ready(const std::string& status) { send("READY=1\nSTATUS=" + status); }
void Notifier::status(const std::string& status) { send("STATUS=" + status); }
void Notifier::watchdog() { send("WATCHDOG=1"); }
void Notifier::reloading(std::int64_t monotonic_us) {
  send("RELOADING=1\nMONOTONIC_USEC=" + std::to_string(monotonic_us) + "\nSTATUS=reloading");
}
void Notifier::reloaded(const std::string& status) { send("READY=1\nSTATUS=" + status); }
void Notifier::stopping() { send("STOPPING=1\nSTATUS=stopping"); }

}  // namespace tank::daemon
