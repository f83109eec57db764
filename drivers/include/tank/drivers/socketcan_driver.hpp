// The rig's driver (`driver.type: "socketcan"`): one can::Channel on the
// rig's interface, the frames of can_protocol.hpp with their end-to-end
// checks.
//
// - Kernel filters pass only the RX IDs (in any frame format, so that an
//   extended, RTR or FD frame on them is seen and counted); error frames are
//   enabled (CAN_RAW_ERR_FILTER).
// - read() drains the socket without blocking, at most max_rx_per_cycle
//   frames (the rest wait for the next read; reads at the bound are
//   counted): the newest valid LevelSensor wins, older valid ones are
//   counted as superseded. The frames on the sensor's ID feed the
//   babbling-node detector (babble_detector.hpp); bus_counters().babbling
//   makes the safety layer hold flow 0.
// - PumpStatus frames (driver.socketcan.pump_status optional or required)
//   go through their own E2E receiver in the same drain; the newest valid
//   one is kept with its receive stamp until read_pump_status() takes it.
//   With absent they are drained and ignored (not checked, not counted).
// - write() sends one PumpCommand without blocking; ENOBUFS/EAGAIN are
//   counted, never waited on.
// - Interface down or gone, bus-off, error-passive: read() reports
//   `unavailable` (the safety layer holds flow 0), and the driver reattaches
//   by itself every reattach interval. On a real controller the state is
//   read with libsocketcan (can_get_state) at that interval and a bus-off is
//   restarted with can_do_restart unless the kernel's restart-ms is set; on
//   vcan, which has no controller state, the state comes from error frames
//   and traffic.
#pragma once

#include <cstddef>
#include <atomic>
#include <cstdint>
#include <string>

#include "tank/drivers/babble_detector.hpp"
#include "tank/drivers/can_channel.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/drivers/driver.hpp"

namespace tank::drivers {

struct SocketCanParams {
  std::string interface { "can0" };
  can::CanIds ids{};
  std::uint32_t rcvbuf_bytes{262144};
  std::uint32_t sndbuf_bytes{65536};
  std::int64_t reattach_interval_ns{500'000'000};
  std::int64_t sensor_timeout_ns{100'000'000};    // LevelSensor E2E timeout (safety.sensor_timeout_ms)
  std::int64_t status_timeout_ns{1'000'000'000};  // PumpStatus E2E timeout
  // Frames one read() takes from the socket at most; the rest wait for the
  // next cycle. The default is config::derived_rx_bound(10 ms, 500 kbit/s);
  // tankd sets config::resolved_max_rx_per_cycle().
  std::size_t max_rx_per_cycle{91};
  BabbleParams babble{};  // the babbling-node detector on the level sensor's ID
  // Whether the rig's pump sends PumpStatus (driver.socketcan.pump_status).
  control::PumpStatusMode pump_status{control::PumpStatusMode::optional};
};

class SocketCanDriver final : public Driver {
 public:
  explicit SocketCanDriver(SocketCanParams params);
  ~SocketCanDriver() override = default;

  std::string_view name() const noexcept override { return "socketcan"; }
  // Opens and binds the socket. Throws DriverError naming the interface and
  // the failing call (e.g. no such device) : tankd exits 69.
  void configure() override;
  void activate(std::int64_t now_ns) override;
  void deactivate(std::int64_t now_ns) noexcept override;
  DriverStatus read(std::int64_t now_ns, LevelSample& out) noexcept override;
  DriverStatus write(std::int64_t now_ns, const PumpCommand& cmd) noexcept override;
  void emergency_stop() noexcept override;
  // The newest valid PumpStatus that read() received since the last call:
  // ok once, then no_new_sample; unavailable when not active; always
  // no_new_sample with pump_status absent.
  DriverStatus read_pump_status(std::int64_t now_ns, PumpStatusSample& out) noexcept override;
  control::PumpStatusMode pump_status_mode() const noexcept override { return p_.pump_status; }
  DriverCounters counters() const noexcept override;
  BusCounters bus_counters() const noexcept override;
  BusLimits bus_limits() const noexcept override { return limits_; }
  // For tests: takes an already-open socket instead of opening the interface
  // (can::Channel::adopt). The driver then behaves as after configure().
  void configure_with(sys::Fd socket) noexcept;

  // Frames activate() drops at most: what queued since configure() (7 x the
  // 555 frames the default receive buffer holds).
  static constexpr std::size_t kMaxStaleFramesAtActivate = 4096;
  // Frames the last activate() dropped.
  std::size_t stale_frames_dropped() const noexcept { return stale_frames_dropped_; }

  can::BusState bus_state() const noexcept { return bus_state_; }
  const can::E2eCounters& level_counters() const noexcept { return level_rx_.counters(); }
  // PumpStatus's E2E classes (zeros with pump_status absent).
  const can::E2eCounters& status_counters() const noexcept { return status_rx_.counters(); }

 private:
  // rx_ns: when the kernel received the frame (Channel::drain).
  void on_frame(const can::CanFrame& f, std::int64_t rx_ns, bool& have_new, can::LevelSensorData& newest,
                std::int64_t& newest_rx_ns) noexcept;
  void on_error_frame(const can::CanFrame& f, std::int64_t rx_ns) noexcept;
  void apply_controller_state(int state) noexcept;
  void check_controller(std::int64_t now_ns) noexcept;

  SocketCanParams p_;
  can::Channel channel_;
  bool active_{false};
  can::BusState bus_state_{can::BusState::error_active};
  std::int64_t last_error_frame_ns_{0};
  bool has_controller_{false};  // a real CAN controller (libsocketcan answers), not vcan
  std::int64_t next_controller_check_ns_{0};
  can::LevelSensorReceiver level_rx_;
  can::PumpStatusReceiver status_rx_;
  PumpStatusSample pump_status_{};  // the newest valid PumpStatus
  bool pump_status_new_{false};     // not yet taken by read_pump_status()
  BabbleDetector babble_;
  std::uint64_t rx_bound_hits_{0};
  std::size_t stale_frames_dropped_{0};
  BusLimits limits_{};
  can::TxSequencer tx_seq_{};
  std::uint32_t sequence_{0};
  DriverCounters counters_{};
  std::uint64_t bus_restarts_{0};
  std::uint64_t foreign_commands_{0};        // valid PumpCommands from another sender
  std::int64_t last_foreign_command_ns_{0};  // when the last of them came
  std::int64_t last_now_ns_{0};              // the latest read()'s time
  std::int64_t last_rx_ns_{0};               // the latest frame's receive time (they never go back)
  // For emergency_stop(), from a signal handler: the counter after the last
  // command's (set before it is sent), and whether the last gasp was sent
  // (write() sends nothing after it).
  std::atomic<std::uint8_t> emergency_counter_{0};
  std::atomic<bool> emergency_stopped_{false};
  static_assert(std::atomic<std::uint8_t>::is_always_lock_free && std::atomic<bool>::is_always_lock_free);
  std::uint64_t error_frames_{0};
};

}  // namespace tank::drivers
