// The one driver interface between tankd's loop and the rig: read the newest
// level sample, write a pump command. The simulated plant (hil/, driver.type
// "sim") and SocketCAN (driver.type "socketcan") implement it; each driver is
// built from its own parameter struct, never from the whole configuration.
//
// Lifecycle: construct (parameters) -> configure() -> activate() ->
// read()/write() once per cycle -> deactivate(). configure/activate throw
// DriverError naming what is wrong; the cycle calls return a DriverStatus and
// never throw, allocate or block.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string_view>

#include "tank/control/controller.hpp"
#include "tank/control/diagnosis_types.hpp"
#include "tank/control/name_table.hpp"

namespace tank::drivers {

enum class DriverStatus : std::uint8_t {
  ok,
  no_new_sample,
  unavailable,
  io_error,
};

// The table of the driver statuses (telemetry's driver.read and
// driver.write), in the enum's order.
struct DriverStatusInfo {
  DriverStatus value;
  std::string_view name;
  std::string_view meaning;
};

inline constexpr DriverStatusInfo kDriverStatuses[] = {
    {DriverStatus::ok, "ok", "a new sample was read, or the command was sent"},
    {DriverStatus::no_new_sample, "no_new_sample", "nothing new since the last read (the sample is unchanged)"},
    {DriverStatus::unavailable, "unavailable",
     "the device or bus is down (CAN bus off or error passive, interface down or gone); the driver keeps trying"},
    {DriverStatus::io_error, "io_error", "a transient error (counted)"},
};
static_assert(control::valid_name_table(kDriverStatuses), "one row per DriverStatus, in its order, with unique names");
inline constexpr auto kDriverStatusNames = control::names_of(kDriverStatuses);

constexpr const char* to_string(DriverStatus s) noexcept { return control::name_of(kDriverStatuses, s); }
constexpr std::optional<DriverStatus> driver_status_from(std::string_view name) noexcept {
  return control::value_named(kDriverStatuses, name);
}

struct LevelSample {
  double level_m{0.0};
  std::int64_t stamp_ns{0};   // CLOCK_MONOTONIC time the sample was taken (or received)
  bool valid{false};          // the sensor's own validity flag
  std::uint32_t sequence{0};  // increments with every new sample
};

// The pump's own report of what it delivers (CAN PumpStatus, or the
// simulated pump's report).
struct PumpStatusSample {
  double delivered_flow_m3_s{0.0};  // the pump's reported delivered flow
  std::int64_t stamp_ns{0};          // CLOCK_MONOTONIC when taken/received
  std::uint8_t fault_bits{0};        // the pump's own fault bits (0: none)
  // The pump's command timeout as it reports it (PumpStatus byte 5; 0: none
  // reported). A simulated pump without one reports 0 and is not checked.
  std::uint32_t command_timeout_ms{0};
  bool reports_command_timeout{false};  // the rig's pump reports its timeout (SocketCAN), so it is checked
  std::uint32_t sequence{0};         // increments with every new status
};

struct PumpCommand {
  double flow_m3_s{0.0};
  bool enable{false};
  control::ControlMode mode{control::ControlMode::nominal};
  bool safe_state{true};
};

// Counters every driver keeps; read by the loop every cycle for telemetry.
struct DriverCounters {
  std::uint64_t samples{0};       // new samples delivered
  std::uint64_t commands{0};      // commands written
  std::uint64_t tx_dropped{0};    // commands that could not be sent (ENOBUFS/EAGAIN, ...)
  std::uint64_t rx_discarded{0};  // older samples superseded within one read
  std::uint64_t io_errors{0};
  std::uint64_t reattaches{0};  // times the device came back
};

// Counters of a driver on a field bus (CAN); a driver without a bus reports
// zeros and bus_state 0 (unknown).
struct BusCounters {
  std::uint64_t bus_restarts{0};  // bus-off restarts requested (can_do_restart)
  // End-to-end checks of the received level frames (IEC 61784-3 classes).
  std::uint64_t e2e_crc{0};          // corruption: CRC mismatch
  std::uint64_t e2e_dlc{0};          // corruption: wrong DLC or reserved bits set
  std::uint64_t e2e_repetition{0};   // unintended repetition: same counter again (rejected)
  std::uint64_t e2e_sequence{0};     // incorrect sequence: counter jumps
  std::uint64_t e2e_lost_frames{0};  // frames missing in those jumps
  std::uint64_t e2e_timeouts{0};     // loss / unacceptable delay: silences longer than the timeout
  std::uint64_t e2e_insertion{0};    // insertion / masquerade / addressing: extended, RTR, FD, foreign frames
  std::uint64_t error_frames{0};     // controller error frames received
  std::uint8_t bus_state{0};         // can::BusState (0 = unknown, 1 = error active, ...)
  // The bounded receive and the babbling-node detector (babble_detector.hpp).
  std::uint64_t rx_bound_hits{0};  // reads whose drain stopped at the bound (more frames may wait)
  std::uint64_t rx_overflows{0};   // frames the kernel dropped because the receive buffer was full
  std::uint64_t babble_events{0};  // babbling episodes so far
  double sensor_frames_hz{0.0};    // frames per second on the level sensor's ID, over the detector's last window
  bool babbling{false};            // a node babbles on the sensor's ID now: the safety layer holds flow 0
  std::uint8_t babble_cause{0};    // BabbleCause of the current or last episode (0 none, 1 rate, 2 bound)
  // Valid PumpCommands on tankd's own command ID that another node sent (the
  // socket does not receive its own frames: CAN_RAW_RECV_OWN_MSGS stays off).
  std::uint64_t foreign_commands{0};
  bool foreign_commander{false};  // one came within the last sensor timeout: the safety layer holds flow 0
};

// What bounds a bus driver's receive, fixed at configure(); zeros for a
// driver without a bus.
struct BusLimits {
  std::uint32_t max_rx_per_cycle{0};  // frames one read() takes at most
  std::uint32_t rcvbuf_bytes{0};      // the socket's receive buffer as the kernel applied it
};

class DriverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class FaultInjector;  // tank/drivers/fault_injector.hpp: simulated plants only

class Driver {
 public:
  Driver() = default;
  virtual ~Driver() = default;
  Driver(const Driver&) = delete;
  Driver& operator=(const Driver&) = delete;
  Driver(Driver&&) = delete;
  Driver& operator=(Driver&&) = delete;

  virtual std::string_view name() const noexcept = 0;

  // Allocate and open what the driver needs. Throws DriverError.
  virtual void configure() = 0;
  // Start exchanging data. Throws DriverError.
  virtual void activate(std::int64_t now_ns) = 0;
  // Writes flow 0 (safe state) first, then stops. Never throws.
  virtual void deactivate(std::int64_t now_ns) noexcept = 0;

  // The last gasp of a dying tankd (a fatal signal: the watchdog's SIGABRT,
  // SIGSEGV, ...): sends the safe-state command (flow 0, disabled, flagged
  // safe) once, from a signal handler. Async-signal-safe: no allocation, no
  // lock, no logging, a single non-blocking send(2); it may run while the
  // loop is in write(). Nothing for a driver whose pump dies with tankd (the
  // in-process simulation). SIGKILL allows no last gasp: then the pump's own
  // command timeout stops it (docs/protocols.md).
  virtual void emergency_stop() noexcept {}

  // The newest sample into `out` (unchanged when there is none).
  virtual DriverStatus read(std::int64_t now_ns, LevelSample& out) noexcept = 0;
  virtual DriverStatus write(std::int64_t now_ns, const PumpCommand& cmd) noexcept = 0;
  // The newest pump status into `out` (unchanged when none new); never
  // blocks, allocates or throws. A driver whose pump reports nothing keeps
  // the default: no_new_sample.
  virtual DriverStatus read_pump_status(std::int64_t /*now_ns*/, PumpStatusSample& /*out*/) noexcept {
    return DriverStatus::no_new_sample;
  }
  // Whether this rig's pump reports its delivered flow (fixed once
  // configure() returned).
  virtual control::PumpStatusMode pump_status_mode() const noexcept { return control::PumpStatusMode::absent; }
  virtual DriverCounters counters() const noexcept = 0;
  virtual BusCounters bus_counters() const noexcept { return {}; }
  // Fixed once configure() returned: safe to read from another thread after that.
  virtual BusLimits bus_limits() const noexcept { return {}; }

  // Plant fault injection, for drivers that simulate the plant; nullptr for
  // the others (the rig's faults are its own).
  virtual FaultInjector* fault_injector() noexcept { return nullptr; }
};

}  // namespace tank::drivers
