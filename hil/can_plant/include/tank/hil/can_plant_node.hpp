// tank-plant's core: a CAN node that plays the rig (level sensor + pump) on a
// HIL bench, in real time.
//
// Every tick (CLOCK_MONOTONIC, absolute deadlines, one plant step sim.step_s
// apart) the node
//   1. drains the socket: PumpCommand frames go through a PumpCommandReceiver
//      (E2E checks; a rejected frame is counted and never used),
//   2. decides the pump's command: the last valid command's flow when it is
//      enabled and not in safe state, 0 when no valid command came for
//      plant.pump_timeout_ms (the drive stops like a real one and restarts
//      with the next valid command),
//   3. integrates hil::Plant (state delay, input transport delay) under the
//      scenario's faults at plant time t = seconds since start,
//   4. at plant.sensor_rate_hz publishes LevelSensor (level + N(0, noise),
//      quantised to 1 um, rolling counter, CRC, valid bit) with the bus faults
//      active at t applied, and writes a CSV row of ground truth,
//   4b. with plant.pump_reports_flow, publishes PumpStatus at the same rate
//      (hil::PumpModel's report: the delivered flow with flow_sensor_bias and
//      N(0, sim.flow_noise_m3_s), quantised to 1 uL/s, the pump's fault bits,
//      its own rolling counter, CRC); none while bus_off is active,
//   5. sends controller error frames for error_passive / bus_off faults (as
//      can-utils' canerrsim does): one at the start, one every 100 ms while
//      active, one CAN_ERR_RESTARTED when the fault ends.
// When the node falls behind (a late wake-up) it integrates the missed steps
// at once (plant time stays tied to wall time) and publishes one frame only.
// A lost interface (ENETDOWN, ENODEV, ...) is looked for again every
// driver.socketcan.reattach_interval_ms; ENOBUFS drops the frame and counts.
#pragma once

#include <csignal>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "tank/config/config.hpp"
#include "tank/drivers/can_channel.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/hil/plant.hpp"
#include "tank/hil/plant_state_file.hpp"
#include "tank/hil/pump_model.hpp"
#include "tank/hil/sensor_model.hpp"

namespace tank::hil {

// The CAN interface cannot be used at start-up (no AF_CAN, no such
// interface, interface down): tank-plant exits 69 (EX_UNAVAILABLE).
class CanUnavailable : public std::runtime_error {
 public:
  CanUnavailable(const std::string& what, int err) : std::runtime_error(what), err_(err) {}
  int error_number() const noexcept { return err_; }

 private:
  int err_;
};

struct CanPlantOptions {
  std::string interface{"vcan0"};
  std::string log_path;    // CSV of ground truth at the sensor rate; empty: none
  double duration_s{0.0};  // plant time to run; <= 0: until stopped
  // The water's state across restarts (plant_state_file.hpp); empty: none.
  // Read when the node is made (if the file exists), written by save_state().
  std::string state_path;
};

struct CanPlantStats {
  // TX
  std::uint64_t level_frames{0};    // LevelSensor frames sent (faulty ones included)
  std::uint64_t pump_status_frames{0};  // PumpStatus frames sent
  std::uint64_t foreign_frames{0};  // foreign_id insertions sent
  std::uint64_t error_frames{0};    // controller error frames sent
  std::uint64_t tx_enobufs{0};      // frames dropped: ENOBUFS / EAGAIN (queue full)
  std::uint64_t tx_errors{0};       // other send errors
  std::uint64_t tx_skipped{0};      // frames not sent because the interface was lost
  std::uint64_t suppressed{0};      // LevelSensor frames not sent by drop / bus_off / sensor_silence
  // Pump
  std::uint64_t pump_timeouts{0};  // valid commands stopped for > pump_timeout_ms (pump stopped)
  // Loop
  std::uint64_t steps{0};
  std::uint64_t late_wakeups{0};     // wake-ups that had to integrate more than one step
  std::uint64_t max_catchup_steps{0};
  std::uint64_t missed_sensor_ticks{0};  // sensor periods skipped while catching up
  std::uint64_t rx_bound_hits{0};        // ticks whose drain stopped at rx_bound_per_tick (a flood on PumpCommand's ID)
  // RX errors, interface losses and reattaches: the channel's counters.
};

class CanPlantNode {
 public:
  // Throws std::invalid_argument for parameters the plant rejects or a
  // state file it cannot resume from, and std::runtime_error when the log
  // file cannot be created.
  CanPlantNode(const config::Config& config, const config::Scenario& scenario, CanPlantOptions options);
  ~CanPlantNode();
  CanPlantNode(const CanPlantNode&) = delete;
  CanPlantNode& operator=(const CanPlantNode&) = delete;

  // Opens the CAN channel. Throws CanUnavailable.
  void open();
  // For tests: takes an already-open socket instead (can::Channel::adopt,
  // e.g. one end of a socketpair(AF_UNIX, SOCK_SEQPACKET)).
  void adopt(sys::Fd socket) noexcept { channel_.adopt(std::move(socket)); }

  // Runs until options.duration_s of plant time or until *stop != 0
  // (a signal handler's flag). Flushes the CSV log before returning. A node
  // resumed from a state file first coasts its plant over the time since
  // the saved one stopped.
  void run(const volatile std::sig_atomic_t* stop);
  // Writes the plant's water state to options.state_path (nothing without
  // one). Throws std::runtime_error when it cannot be written.
  void save_state() const;
  // How long the resumed plant coasted before plant time 0 (0: not resumed).
  double coasted_s() const noexcept { return coasted_s_; }

  const CanPlantStats& stats() const noexcept { return stats_; }
  const drivers::can::E2eCounters& command_counters() const noexcept { return cmd_rx_.counters(); }
  double level_m() const noexcept { return plant_.level_m(); }
  double time_s() const noexcept { return plant_.time_s(); }
  // Frames one tick (one sim.step_s) takes from the socket at most.
  std::uint32_t rx_bound_per_tick() const noexcept { return rx_bound_per_tick_; }
  // The parameters the node's plant runs with (sim.input_delay_s, sim.plant_model over model.*).
  const PlantParams& plant_params() const noexcept { return plant_.params(); }

  // One JSON object: frames sent, commands accepted/rejected by class, pump
  // timeouts, final level, loop statistics.
  std::string summary_json() const;

 private:
  using BusMask = std::uint16_t;
  static constexpr BusMask bus_bit(config::BusFaultType t) noexcept {
    return static_cast<BusMask>(1U << static_cast<unsigned>(t));
  }

  bool send(const drivers::can::CanFrame& f, std::int64_t now_ns) noexcept;
  void drain_rx(std::int64_t now_ns) noexcept;
  BusMask bus_faults_at(double t_s) const noexcept;
  void publish(double t_s, BusMask bus, std::int64_t now_ns) noexcept;
  void publish_pump_status(double t_s, double u_m3_s, BusMask bus, std::int64_t now_ns) noexcept;
  void error_frames(double t_s, BusMask bus, std::int64_t now_ns) noexcept;
  void log_row(double t_s, BusMask bus, bool sent, std::uint32_t level_um) noexcept;

  config::Config config_;
  config::Scenario scenario_;
  CanPlantOptions options_;
  Plant plant_;
  std::optional<SavedPlant> resumed_;  // the state file read at construction
  double coasted_s_{0.0};
  FaultSchedule schedule_;
  drivers::can::PumpCommandReceiver cmd_rx_;
  drivers::can::TxSequencer level_seq_{};
  drivers::can::TxSequencer foreign_seq_{};
  drivers::can::TxSequencer status_seq_{};
  std::uint8_t last_level_counter_{0};
  bool have_level_counter_{false};
  SensorModel sensor_;
  PumpModel pump_;
  std::uint32_t status_id_;
  std::uint8_t pump_timeout_10ms_;  // PumpStatus byte 5: plant.pump_timeout_ms, rounded up to 10 ms
  drivers::can::Channel channel_;
  std::uint32_t level_id_;
  std::uint32_t command_id_;
  std::uint32_t foreign_id_{0};
  std::int64_t step_ns_;
  std::uint64_t sensor_period_steps_;
  std::uint32_t rx_bound_per_tick_;  // config::derived_rx_bound(sim.step_s, driver.socketcan.bitrate_bps)

  // Pump state (for the log).
  double cmd_flow_m3_s_{0.0};  // the last valid command's flow
  bool cmd_valid_{false};      // a valid command younger than pump_timeout_ms
  bool pump_on_{false};
  bool had_command_{false};
  double cmd_age_ms_{-1.0};  // the newest valid command's age at this tick (CSV cmd_age_ms); < 0: none yet

  // Error-frame state per fault type.
  BusMask prev_bus_{0};
  double next_err_passive_s_{0.0};
  double next_bus_off_s_{0.0};

  double start_realtime_s_{0.0};  // CLOCK_REALTIME at plant time 0
  std::int64_t t0_ns_{0};         // CLOCK_MONOTONIC at plant time 0
  std::int64_t tick_ns_{0};       // CLOCK_MONOTONIC at this tick's wake-up (CSV late_ms)

  std::FILE* log_{nullptr};
  CanPlantStats stats_{};
};

}  // namespace tank::hil
