#include "tank/drivers/socketcan_driver.hpp"

#include "tank/drivers/can_socket.hpp"

#include <libsocketcan.h>
#include <linux/can.h>
#include <linux/can/netlink.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

namespace tank::drivers {

namespace {

// vcan has no controller to ask: error-passive and bus-off hold until an
// error frame says restarted, or valid traffic flows this long without one.
constexpr std::int64_t kErrorQuietNs = 1'000'000'000;

}  // namespace

SocketCanDriver::SocketCanDriver(const config::Config& config)
    : interface_(config.driver.socketcan.interface),
      ids_{config.driver.socketcan.level_sensor_id, config.driver.socketcan.pump_command_id,
           config.driver.socketcan.pump_status_id},
      rcvbuf_bytes_(config.driver.socketcan.rcvbuf_bytes),
      sndbuf_bytes_(config.driver.socketcan.sndbuf_bytes),
      reattach_interval_ns_(static_cast<std::int64_t>(config.driver.socketcan.reattach_interval_ms * 1e6)),
      level_rx_(config.driver.socketcan.level_sensor_id,
                static_cast<std::int64_t>(config.safety.sensor_timeout_ms * 1e6)),
      status_rx_(config.driver.socketcan.pump_status_id, 1'000'000'000) {}

SocketCanDriver::~SocketCanDriver() { close_socket(); }

bool SocketCanDriver::open_socket(int& err) noexcept {
  // Only the RX IDs, in any format, so that an extended or remote frame on
  // them is seen and counted, not used; all error frames.
  fd_ = can::open_raw_socket({interface_.c_str(), {ids_.level_sensor, ids_.pump_status}, true, rcvbuf_bytes_,
                              sndbuf_bytes_},
                             err);
  return fd_ >= 0;
}

void SocketCanDriver::close_socket() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void SocketCanDriver::configure() {
  int err = 0;
  close_socket();
  if (!open_socket(err)) {
    throw DriverError("socketcan: interface " + interface_ + " (driver.socketcan.interface): " + std::strerror(err) +
                      (err == EAFNOSUPPORT ? " (this kernel has no CAN support)" : ""));
  }
  attached_ = true;
  // A real controller reports its state over netlink; vcan has none, and
  // there the state comes from error frames and traffic only.
  int state = 0;
  has_controller_ = ::can_get_state(interface_.c_str(), &state) == 0;
  if (has_controller_) apply_controller_state(state);
}

void SocketCanDriver::apply_controller_state(int state) noexcept {
  switch (state) {
    case CAN_STATE_BUS_OFF: bus_state_ = can::BusState::bus_off; break;
    case CAN_STATE_ERROR_PASSIVE: bus_state_ = can::BusState::error_passive; break;
    case CAN_STATE_ERROR_WARNING: bus_state_ = can::BusState::error_warning; break;
    default: bus_state_ = can::BusState::error_active; break;
  }
}

void SocketCanDriver::check_controller(std::int64_t now_ns) noexcept {
  // At most every reattach interval: these are netlink round trips.
  if (!has_controller_ || now_ns < next_controller_check_ns_) return;
  next_controller_check_ns_ = now_ns + reattach_interval_ns_;
  int state = 0;
  if (::can_get_state(interface_.c_str(), &state) != 0) return;
  apply_controller_state(state);
  if (state == CAN_STATE_BUS_OFF) {
    // The kernel restarts by itself when restart-ms is set; otherwise ask.
    std::uint32_t restart_ms = 0;
    if (::can_get_restart_ms(interface_.c_str(), &restart_ms) == 0 && restart_ms == 0) {
      if (::can_do_restart(interface_.c_str()) == 0) {
        ++counters_.bus_restarts;
      } else {
        ++counters_.io_errors;  // e.g. EPERM without CAP_NET_ADMIN: configure restart-ms instead
      }
    }
  }
}

void SocketCanDriver::activate(std::int64_t now_ns) {
  if (fd_ < 0) throw DriverError("socketcan: activate before configure");
  level_rx_.reset(now_ns);
  status_rx_.reset(now_ns);
  active_ = true;
}

void SocketCanDriver::deactivate(std::int64_t now_ns) noexcept {
  if (active_) {
    PumpCommand off;
    off.flow_m3_s = 0.0;
    off.enable = false;
    off.safe_state = true;
    write(now_ns, off);
  }
  active_ = false;
  close_socket();
}

void SocketCanDriver::lost(std::int64_t now_ns) noexcept {
  if (attached_) {
    attached_ = false;
    close_socket();
  }
  next_reattach_ns_ = now_ns + reattach_interval_ns_;
}

void SocketCanDriver::try_reattach(std::int64_t now_ns) noexcept {
  if (now_ns < next_reattach_ns_) return;
  int err = 0;
  if (open_socket(err)) {
    attached_ = true;
    bus_state_ = can::BusState::error_active;
    level_rx_.reset(now_ns);
    ++counters_.reattaches;
  } else {
    next_reattach_ns_ = now_ns + reattach_interval_ns_;
  }
}

void SocketCanDriver::on_error_frame(const can::CanFrame& f, std::int64_t now_ns) noexcept {
  ++counters_.error_frames;
  last_error_frame_ns_ = now_ns;
  const can::ErrorFrameInfo info = can::classify_error_frame(f);
  if (info.state != can::BusState::unchanged) bus_state_ = info.state;
}

DriverStatus SocketCanDriver::read(std::int64_t now_ns, LevelSample& out) noexcept {
  if (!active_) return DriverStatus::unavailable;
  if (!attached_) {
    try_reattach(now_ns);
    if (!attached_) return DriverStatus::unavailable;
  }
  bool have_new = false;
  can::LevelSensorData newest{};
  canfd_frame k{};
  while (true) {
    const ssize_t n = ::recv(fd_, &k, sizeof k, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      if (errno == EINTR) continue;
      ++counters_.io_errors;
      if (can::interface_lost(errno)) {
        lost(now_ns);
        return DriverStatus::unavailable;
      }
      break;
    }
    if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
      ++counters_.io_errors;
      continue;
    }
    const can::CanFrame f = can::from_kernel(k, n == static_cast<ssize_t>(CANFD_MTU));
    switch (can::route_rx(f, ids_)) {
      case can::RxRoute::error_frame: on_error_frame(f, now_ns); break;
      case can::RxRoute::pump_status: status_rx_.receive(f, now_ns); break;
      case can::RxRoute::level_sensor: {
        const auto r = level_rx_.receive(f, now_ns);
        if (r.value) {
          if (have_new) ++counters_.rx_discarded;
          newest = *r.value;
          have_new = true;
          // vcan has no controller to ask: error-passive and bus-off hold until an
          // error frame says restarted / back to active, or until valid traffic
          // has flowed for kErrorQuietNs without any error frame.
          if ((bus_state_ == can::BusState::bus_off || bus_state_ == can::BusState::error_passive) &&
              now_ns - last_error_frame_ns_ > kErrorQuietNs) {
            bus_state_ = can::BusState::error_active;
          }
        }
        break;
      }
    }
  }
  level_rx_.poll(now_ns);
  check_controller(now_ns);
  if (bus_state_ == can::BusState::bus_off || bus_state_ == can::BusState::error_passive) {
    return DriverStatus::unavailable;
  }
  if (!have_new) return DriverStatus::no_new_sample;
  out.level_m = newest.level_m();
  out.valid = newest.valid;
  out.stamp_ns = now_ns;
  out.sequence = ++sequence_;
  ++counters_.samples;
  return DriverStatus::ok;
}

DriverStatus SocketCanDriver::write(std::int64_t now_ns, const PumpCommand& cmd) noexcept {
  if (!active_) return DriverStatus::unavailable;
  if (!attached_) return DriverStatus::unavailable;
  const bool on = cmd.enable && !cmd.safe_state && std::isfinite(cmd.flow_m3_s);
  const can::EncodedFrame e = can::encode_pump_command(
      on ? cmd.flow_m3_s : 0.0, on, cmd.mode == control::ControlMode::ftc ? can::PumpMode::ftc : can::PumpMode::nominal,
      !on, tx_seq_.next(), ids_.pump_command);
  can_frame k{};
  k.can_id = e.frame.id & CAN_SFF_MASK;
  k.len = e.frame.dlc;
  for (std::size_t i = 0; i < 8; ++i) k.data[i] = e.frame.data[i];
  const ssize_t n = ::send(fd_, &k, sizeof k, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(sizeof k)) {
    ++counters_.commands;
    return DriverStatus::ok;
  }
  const int err = n < 0 ? errno : EIO;
  ++counters_.tx_dropped;
  if (err == ENOBUFS || err == EAGAIN || err == EWOULDBLOCK) return DriverStatus::io_error;
  ++counters_.io_errors;
  if (can::interface_lost(err)) {
    lost(now_ns);
    return DriverStatus::unavailable;
  }
  return DriverStatus::io_error;
}

DriverCounters SocketCanDriver::counters() const noexcept {
  DriverCounters c = counters_;
  const auto& l = level_rx_.counters();
  c.e2e_crc = l.crc;
  c.e2e_dlc = l.dlc + l.reserved;
  c.e2e_repetition = l.repetition;
  c.e2e_sequence = l.sequence;
  c.e2e_lost_frames = l.lost_frames;
  c.e2e_timeouts = l.timeouts;
  c.e2e_insertion = l.foreign_id + l.extended_id + l.rtr + l.fd;
  c.bus_state = static_cast<std::uint8_t>(bus_state_);
  return c;
}

}  // namespace tank::drivers
