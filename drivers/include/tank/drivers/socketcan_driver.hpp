// The rig's driver (`driver.type: "socketcan"`): a raw AF_CAN socket on
// driver.socketcan.interface, the frames of can_protocol.hpp with their
// end-to-end checks.
//
// - Kernel filters pass only the RX IDs (in any frame format, so that an
//   extended, RTR or FD frame on them is seen and counted); error frames are
//   enabled (CAN_RAW_ERR_FILTER).
// - read() drains the socket without blocking: the newest valid LevelSensor
//   wins, older valid ones are counted as superseded.
// - write() sends one PumpCommand without blocking; ENOBUFS/EAGAIN are
//   counted, never waited on.
// - Interface down or gone, bus-off, error-passive: read() reports
//   `unavailable` (the safety layer holds flow 0), and the driver reattaches
//   by itself every driver.socketcan.reattach_interval_ms. On a real
//   controller the state is read with libsocketcan (can_get_state) at that
//   interval and a bus-off is restarted with can_do_restart unless the
//   kernel's restart-ms is set; on vcan, which has no controller state, the
//   state comes from error frames and traffic.
#pragma once

#include <cstdint>
#include <string>

#include "tank/config/config.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/drivers/driver.hpp"

namespace tank::drivers {

class SocketCanDriver final : public Driver {
 public:
  explicit SocketCanDriver(const config::Config& config);
  ~SocketCanDriver() override;

  std::string_view name() const noexcept override { return "socketcan"; }
  // Opens and binds the socket. Throws DriverError naming the interface and
  // the failing call (e.g. no such device) : tankd exits 69.
  void configure() override;
  void activate(std::int64_t now_ns) override;
  void deactivate(std::int64_t now_ns) noexcept override;
  DriverStatus read(std::int64_t now_ns, LevelSample& out) noexcept override;
  DriverStatus write(std::int64_t now_ns, const PumpCommand& cmd) noexcept override;
  DriverCounters counters() const noexcept override;

  can::BusState bus_state() const noexcept { return bus_state_; }
  const can::E2eCounters& level_counters() const noexcept { return level_rx_.counters(); }

 private:
  bool open_socket(int& err) noexcept;
  void close_socket() noexcept;
  void lost(std::int64_t now_ns) noexcept;
  void try_reattach(std::int64_t now_ns) noexcept;
  void on_error_frame(const can::CanFrame& f, std::int64_t now_ns) noexcept;
  void apply_controller_state(int state) noexcept;
  void check_controller(std::int64_t now_ns) noexcept;

  std::string interface_;
  can::CanIds ids_;
  std::uint32_t rcvbuf_bytes_;
  std::uint32_t sndbuf_bytes_;
  std::int64_t reattach_interval_ns_;
  int fd_{-1};
  bool active_{false};
  bool attached_{false};
  std::int64_t next_reattach_ns_{0};
  can::BusState bus_state_{can::BusState::error_active};
  std::int64_t last_error_frame_ns_{0};
  bool has_controller_{false};  // a real CAN controller (libsocketcan answers), not vcan
  std::int64_t next_controller_check_ns_{0};
  can::LevelSensorReceiver level_rx_;
  can::PumpStatusReceiver status_rx_;
  can::TxSequencer tx_seq_{};
  std::uint32_t sequence_{0};
  DriverCounters counters_{};
};

}  // namespace tank::drivers
