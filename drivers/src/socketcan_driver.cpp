#include "tank/drivers/socketcan_driver.hpp"

#include <libsocketcan.h>
#include <linux/can/netlink.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

namespace tank::drivers {

namespace {

// vcan has no controller to ask: error-passive and bus-off hold until an
// error frame says restarted, or valid traffic flows this long without one.
constexpr std::int64_t kErrorQuietNs = 1'000'000'000;

can::ChannelOptions channel_options(const SocketCanParams& p) {
  can::ChannelOptions o;
  o.interface = p.interface;
  // Only the RX IDs, in any format, so that an extended or remote frame on
  // them is seen and counted, not used; all error frames. tankd's own command
  // ID too: the socket never receives its own frames (CAN_RAW_RECV_OWN_MSGS
  // is off; loopback stays on so other local senders are seen), so a
  // PumpCommand that arrives is another commander's.
  o.receive({p.ids.level_sensor, p.ids.pump_status, p.ids.pump_command});
  o.error_frames = true;
  o.rcvbuf_bytes = p.rcvbuf_bytes;
  o.sndbuf_bytes = p.sndbuf_bytes;
  o.reattach_interval_ns = p.reattach_interval_ns;
  return o;
}

}  // namespace

SocketCanDriver::SocketCanDriver(SocketCanParams params)
    : p_(std::move(params)),
      channel_(channel_options(p_)),
      level_rx_(p_.ids.level_sensor, p_.sensor_timeout_ns),
      status_rx_(p_.ids.pump_status, p_.status_timeout_ns),
      babble_(p_.babble) {
  limits_.max_rx_per_cycle = static_cast<std::uint32_t>(p_.max_rx_per_cycle);
}

void SocketCanDriver::configure_with(sys::Fd socket) noexcept {
  channel_.adopt(std::move(socket));
  has_controller_ = false;
}

void SocketCanDriver::configure() {
  int err = 0;
  if (!channel_.open(err)) {
    throw DriverError("socketcan: interface " + p_.interface + " (driver.socketcan.interface): " + std::strerror(err) +
                      (err == EAFNOSUPPORT ? " (this kernel has no CAN support)" : ""));
  }
  limits_.rcvbuf_bytes = channel_.effective_rcvbuf_bytes();
  // A real controller reports its state over netlink; vcan has none, and
  // there the state comes from error frames and traffic only.
  int state = 0;
  has_controller_ = ::can_get_state(p_.interface.c_str(), &state) == 0;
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
  next_controller_check_ns_ = now_ns + p_.reattach_interval_ns;
  int state = 0;
  if (::can_get_state(p_.interface.c_str(), &state) != 0) return;
  apply_controller_state(state);
  if (state == CAN_STATE_BUS_OFF) {
    // The kernel restarts by itself when restart-ms is set; otherwise ask.
    std::uint32_t restart_ms = 0;
    if (::can_get_restart_ms(p_.interface.c_str(), &restart_ms) == 0 && restart_ms == 0) {
      if (::can_do_restart(p_.interface.c_str()) == 0) {
        ++bus_restarts_;
      } else {
        ++counters_.io_errors;  // e.g. EPERM without CAP_NET_ADMIN: configure restart-ms instead
      }
    }
  }
}

void SocketCanDriver::activate(std::int64_t now_ns) {
  if (!channel_.attached()) throw DriverError("socketcan: activate before configure");
  // What queued between configure() and now is older than the first cycle:
  // dropped, so that the first reads neither take a stale sample nor count
  // that backlog as a flood. Bounded: a flood going on now is the
  // detector's to find.
  const can::DrainResult stale = channel_.drain(now_ns, kMaxStaleFramesAtActivate, [](const can::CanFrame&) {});
  stale_frames_dropped_ = stale.taken;
  level_rx_.reset(now_ns);
  status_rx_.reset(now_ns);
  babble_.reset(now_ns);
  last_rx_ns_ = now_ns;
  pump_status_new_ = false;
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
  channel_.close();
}

void SocketCanDriver::on_error_frame(const can::CanFrame& f, std::int64_t rx_ns) noexcept {
  ++error_frames_;
  last_error_frame_ns_ = rx_ns;
  const can::ErrorFrameInfo info = can::classify_error_frame(f);
  if (info.state != can::BusState::unknown) bus_state_ = info.state;
}

void SocketCanDriver::on_frame(const can::CanFrame& f, std::int64_t rx_ns, bool& have_new,
                               can::LevelSensorData& newest, std::int64_t& newest_rx_ns) noexcept {
  // A valid PumpCommand on tankd's ID is another commander's (see
  // channel_options); anything else on that ID is an insertion, counted by
  // the level receiver below.
  if (!f.error && f.id == p_.ids.pump_command &&
      can::decode_pump_command(f, p_.ids.pump_command).status == can::RxStatus::accepted) {
    ++foreign_commands_;
    last_foreign_command_ns_ = rx_ns;
    return;
  }
  switch (can::route_rx(f, p_.ids)) {
    case can::RxRoute::error_frame: on_error_frame(f, rx_ns); break;
    case can::RxRoute::pump_status: {
      if (p_.pump_status == control::PumpStatusMode::absent) break;  // not expected: ignored
      const auto r = status_rx_.receive(f, rx_ns);
      if (r.value) {
        pump_status_.delivered_flow_m3_s = r.value->delivered_m3_s();
        pump_status_.fault_bits = r.value->faults;
        pump_status_.command_timeout_ms = r.value->command_timeout_ms();
        pump_status_.reports_command_timeout = true;
        pump_status_.stamp_ns = rx_ns;
        ++pump_status_.sequence;
        pump_status_new_ = true;
      }
      break;
    }
    case can::RxRoute::level_sensor: {
      const auto r = level_rx_.receive(f, rx_ns);
      if (r.value) {
        if (have_new) ++counters_.rx_discarded;
        newest = *r.value;
        newest_rx_ns = rx_ns;
        have_new = true;
        // vcan has no controller to ask: error-passive and bus-off hold until an
        // error frame says restarted / back to active, or until valid traffic
        // has flowed for kErrorQuietNs without any error frame.
        if ((bus_state_ == can::BusState::bus_off || bus_state_ == can::BusState::error_passive) &&
            rx_ns - last_error_frame_ns_ > kErrorQuietNs) {
          bus_state_ = can::BusState::error_active;
        }
      }
      break;
    }
  }
}

DriverStatus SocketCanDriver::read(std::int64_t now_ns, LevelSample& out) noexcept {
  if (!active_) return DriverStatus::unavailable;
  if (!channel_.attached()) {
    if (!channel_.maybe_reattach(now_ns)) return DriverStatus::unavailable;
    bus_state_ = can::BusState::error_active;
    level_rx_.reset(now_ns);
    status_rx_.reset(now_ns);
    babble_.reset(now_ns);
    last_rx_ns_ = now_ns;
  }
  last_now_ns_ = now_ns;
  bool have_new = false;
  can::LevelSensorData newest{};
  std::int64_t sample_rx_ns = now_ns;  // when the newest valid level frame came
  bool first = true;
  std::int64_t first_rx_ns = now_ns;  // the drain's first and last frames' receive times
  std::int64_t last_rx_ns = now_ns;
  std::int64_t first_sensor_rx_ns = now_ns;
  std::uint64_t sensor_frames = 0;  // on the sensor's ID, valid or not (the kernel filter passes it in any format)
  const can::DrainResult drained =
      channel_.drain(now_ns, p_.max_rx_per_cycle, [&](const can::CanFrame& f, std::int64_t rx_ns) {
        // Kernel receive times on tankd's clock, kept in queue order and
        // never in the future, whatever CLOCK_REALTIME did.
        rx_ns = std::clamp(rx_ns, std::min(last_rx_ns_, now_ns), now_ns);
        last_rx_ns_ = rx_ns;
        if (first) first_rx_ns = rx_ns;
        first = false;
        last_rx_ns = rx_ns;
        if (!f.error && (f.id & can::kStandardIdMax) == p_.ids.level_sensor && sensor_frames++ == 0) {
          first_sensor_rx_ns = rx_ns;
        }
        on_frame(f, rx_ns, have_new, newest, sample_rx_ns);
      });
  if (drained.lost) return DriverStatus::unavailable;
  if (drained.bound_hit) ++rx_bound_hits_;
  // A drain at its bound whose frames came no faster than the bus's own
  // traffic is the backlog of a stall of tankd, not a flood.
  const bool backlog = drained.bound_hit && babble_.is_backlog(drained.frames, last_rx_ns - first_rx_ns);
  babble_.update(now_ns, sensor_frames, drained.bound_hit, backlog, first_sensor_rx_ns);
  level_rx_.poll(now_ns);
  if (p_.pump_status != control::PumpStatusMode::absent) (void)status_rx_.poll(now_ns);
  check_controller(now_ns);
  if (bus_state_ == can::BusState::bus_off || bus_state_ == can::BusState::error_passive) {
    return DriverStatus::unavailable;
  }
  if (!have_new) return DriverStatus::no_new_sample;
  out.level_m = newest.level_m();
  out.valid = newest.valid;
  out.stamp_ns = sample_rx_ns;
  out.sequence = ++sequence_;
  ++counters_.samples;
  return DriverStatus::ok;
}

DriverStatus SocketCanDriver::write(std::int64_t now_ns, const PumpCommand& cmd) noexcept {
  if (!active_ || !channel_.attached()) return DriverStatus::unavailable;
  if (emergency_stopped_.load(std::memory_order_acquire)) return DriverStatus::unavailable;
  const bool on = cmd.enable && !cmd.safe_state && std::isfinite(cmd.flow_m3_s);
  const std::uint8_t counter = tx_seq_.next();
  emergency_counter_.store(tx_seq_.peek(), std::memory_order_release);
  const can::EncodedFrame e = can::encode_pump_command(on ? cmd.flow_m3_s : 0.0, on, can::pump_mode_of(cmd.mode), !on,
                                                       counter, p_.ids.pump_command);
  switch (channel_.send(e.frame, now_ns)) {
    case can::SendStatus::sent: ++counters_.commands; return DriverStatus::ok;
    case can::SendStatus::queue_full: ++counters_.tx_dropped; return DriverStatus::io_error;
    case can::SendStatus::error:
      ++counters_.tx_dropped;
      ++counters_.io_errors;
      return DriverStatus::io_error;
    case can::SendStatus::lost:
      ++counters_.tx_dropped;
      ++counters_.io_errors;
      return DriverStatus::unavailable;
    case can::SendStatus::detached: break;
  }
  return DriverStatus::unavailable;
}

void SocketCanDriver::emergency_stop() noexcept {
  // The counter after the last command's, so the pump takes it as the next
  // one (the same counter again would be a repetition it drops). A command
  // the loop is sending at this instant on another core can still reach the
  // pump after this one; the pump's own timeout bounds that.
  if (emergency_stopped_.exchange(true, std::memory_order_acq_rel)) return;
  const can::EncodedFrame e =
      can::encode_pump_command(0.0, false, can::PumpMode::nominal, true,
                               emergency_counter_.load(std::memory_order_acquire), p_.ids.pump_command);
  (void)channel_.send_from_signal_handler(e.frame);
}

DriverStatus SocketCanDriver::read_pump_status(std::int64_t /*now_ns*/, PumpStatusSample& out) noexcept {
  if (!active_) return DriverStatus::unavailable;
  if (!pump_status_new_) return DriverStatus::no_new_sample;
  out = pump_status_;
  pump_status_new_ = false;
  return DriverStatus::ok;
}

DriverCounters SocketCanDriver::counters() const noexcept {
  DriverCounters c = counters_;
  c.io_errors += channel_.counters().rx_errors;
  c.reattaches = channel_.counters().reattaches;
  return c;
}

BusCounters SocketCanDriver::bus_counters() const noexcept {
  BusCounters c;
  const auto& l = level_rx_.counters();
  c.bus_restarts = bus_restarts_;
  c.e2e_crc = l.crc;
  c.e2e_dlc = l.dlc + l.reserved;
  c.e2e_repetition = l.repetition;
  c.e2e_sequence = l.sequence;
  c.e2e_lost_frames = l.lost_frames;
  c.e2e_timeouts = l.timeouts;
  c.e2e_insertion = l.foreign_id + l.extended_id + l.rtr + l.fd;
  c.error_frames = error_frames_;
  c.bus_state = static_cast<std::uint8_t>(bus_state_);
  c.rx_bound_hits = rx_bound_hits_;
  c.rx_overflows = channel_.counters().rx_overflows;
  c.babble_events = babble_.events();
  c.sensor_frames_hz = babble_.window_rate_hz();
  c.babbling = babble_.babbling();
  c.babble_cause = static_cast<std::uint8_t>(babble_.cause());
  c.foreign_commands = foreign_commands_;
  c.foreign_commander = foreign_commands_ > 0 && last_now_ns_ - last_foreign_command_ns_ <= p_.sensor_timeout_ns;
  return c;
}

}  // namespace tank::drivers
