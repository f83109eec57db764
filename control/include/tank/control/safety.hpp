// The safety layer between the controller and the driver. Independent of the
// law: it only sees the sample, the clock and the requested flow, and decides
// the flow that reaches the pump. The pump's safe state is flow 0.
//
// Priority: an unreachable rig (driver fault) over a babbling node on the
// sensor's ID over a latched sensor state over sensor faults (the sample's
// own, then the diagnosis's verdict on it) over overflow (level >= high-high,
// judged on a trusted sample) over the other latched states over the pump's
// and the diagnosis's states over running. After a fault, `recovery_samples` good
// samples in a row are needed before the requested flow is passed through
// again. A babbling node shows even before the first valid sample (the
// operator must see it); every other fault leaves startup as it is. Pure logic: no clock of
// its own, no I/O, no allocation.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <optional>
#include <string_view>

#include "tank/control/diagnosis_types.hpp"
#include "tank/control/name_table.hpp"

namespace tank::control {

enum class SafetyState : std::uint8_t {
  startup,
  running,
  sensor_timeout,
  sensor_invalid,
  sensor_nan,
  high_high,
  stopped,
  driver_fault,
  babbling,
  // Diagnosis (diagnosis.hpp). The sensor states, fault_stop and
  // accommodation_limit latch until acknowledged: the condition that raised
  // them may vanish while its cause stays (a sensor that jumped to 0 reads a
  // steady 0 afterwards).
  sensor_jump,
  sensor_flatline,
  sensor_implausible,
  pump_fault,
  pump_status_missing,
  fault_stop,
  accommodation_limit,
  accommodation_impossible,
  // The bus (driver.hpp BusCounters::foreign_commander) and the pump's report.
  foreign_commander,
  pump_timeout_too_long,
};

// The longest a pump node may hold its last PumpCommand before it goes to
// flow 0 (docs/protocols.md, the pump's fail-safe). A pump whose PumpStatus
// reports a longer timeout (or none) is refused: were tankd to die, such a
// pump would run on unattended for longer. Fixed, not tied to
// safety.sensor_timeout_ms: that bounds how old tankd's samples may be, while
// this bounds how long the rig runs with no tankd at all; 1 s is the
// plant.pump_timeout_ms maximum too.
inline constexpr std::uint32_t kMaxPumpCommandTimeoutMs = 1000;

// The flow a state lets through to the pump.
enum class SafetyFlow : std::uint8_t {
  zero,       // the pump's safe state: flow 0 whatever the law asks
  requested,  // the law's flow, clamped to [0, q_max]
};

// The table of the safety states: one row per state, in the enum's order. A
// state's name (telemetry, status, the journal, /metrics, the dashboard,
// tankctl), whether it is a fault (telemetry's `faults` lists it), the flow it
// forces, and how the dashboard draws it all come from its row.
struct SafetyStateInfo {
  SafetyState value;
  std::string_view name;
  bool fault;  // a fault: listed in telemetry's `faults`, red in tankctl watch
  SafetyFlow flow;
  std::string_view meaning;
  std::string_view colour;        // the dashboard's timeline and legend (presentation)
  std::string_view badge_colour;  // the dashboard's state badge (presentation)
  bool latched{false};  // held until acknowledged (SafetyLayer::acknowledge)
};

inline constexpr SafetyStateInfo kSafetyStates[] = {
    {SafetyState::startup, "startup", false, SafetyFlow::zero, "no valid sample yet", "#3b7dd8", "#3b7dd8"},
    {SafetyState::running, "running", false, SafetyFlow::requested, "the requested flow passes, clamped to [0, q_max]",
     "#2e9e4f", "#2e9e4f"},
    {SafetyState::sensor_timeout, "sensor_timeout", true, SafetyFlow::zero,
     "the newest sample is older than safety.sensor_timeout_ms", "#e07b00", "#e07b00"},
    {SafetyState::sensor_invalid, "sensor_invalid", true, SafetyFlow::zero, "the sensor flags its sample invalid",
     "#f0a030", "#e07b00"},
    {SafetyState::sensor_nan, "sensor_nan", true, SafetyFlow::zero, "the sample is not finite", "#d4a017", "#e07b00"},
    {SafetyState::high_high, "high_high", true, SafetyFlow::zero,
     "the level is at or above safety.level_high_high_m (judged on a trusted sample)", "#c62828", "#c62828"},
    {SafetyState::stopped, "stopped", false, SafetyFlow::zero, "tankd is shutting down (latched)", "#6b7280",
     "#6b7280"},
    {SafetyState::driver_fault, "driver_fault", true, SafetyFlow::zero,
     "the driver reports the rig unreachable (bus off, error passive, interface down)", "#8e24aa", "#c62828"},
    {SafetyState::babbling, "babbling", true, SafetyFlow::zero,
     "a node floods the level sensor's ID (the driver's babbling detector)", "#ad1457", "#c62828"},
    {SafetyState::sensor_jump, "sensor_jump", true, SafetyFlow::zero,
     "the level reading moved faster than the plant physically can (latched)", "#5d4037", "#c62828", true},
    {SafetyState::sensor_flatline, "sensor_flatline", true, SafetyFlow::zero,
     "the level reading stopped moving although the sensor is declared noisy (latched)", "#795548", "#c62828",
     true},
    {SafetyState::sensor_implausible, "sensor_implausible", true, SafetyFlow::zero,
     "the level reading rose faster than the delivered flow can fill the tank (latched)", "#8d6e63", "#c62828",
     true},
    {SafetyState::pump_fault, "pump_fault", true, SafetyFlow::zero, "the pump reports a fault of its own",
     "#283593", "#c62828"},
    {SafetyState::pump_status_missing, "pump_status_missing", true, SafetyFlow::zero,
     "PumpStatus is required (driver.socketcan.pump_status) and missing or older than safety.sensor_timeout_ms",
     "#3949ab", "#e07b00"},
    {SafetyState::fault_stop, "fault_stop", true, SafetyFlow::zero,
     "a pump fault or leak was isolated and its reaction is stop (diagnosis.on_pump_fault, diagnosis.on_leak; "
     "latched)", "#00695c", "#c62828", true},
    {SafetyState::accommodation_limit, "accommodation_limit", true, SafetyFlow::zero,
     "the flow spent on a lost flow would, were the loss a sensor error, have filled the tank to "
     "safety.level_high_high_m - diagnosis.twin_margin_m (latched)", "#00838f", "#c62828", true},
    {SafetyState::accommodation_impossible, "accommodation_impossible", true, SafetyFlow::requested,
     "a pump fault or leak needs more than q_max: the law's flow passes, at q_max, and the level still falls",
     "#f9a825", "#e07b00"},
    {SafetyState::foreign_commander, "foreign_commander", true, SafetyFlow::zero,
     "another node sends valid PumpCommands on tankd's command ID (a second tankd, a test sender): the pump is "
     "not tankd's alone (latched)", "#b71c1c", "#c62828", true},
    {SafetyState::pump_timeout_too_long, "pump_timeout_too_long", true, SafetyFlow::zero,
     "PumpStatus reports a pump command timeout of none or above 1000 ms: the pump would hold its last command "
     "longer than tankd allows", "#1a237e", "#c62828"},
};
static_assert(valid_name_table(kSafetyStates), "one row per SafetyState, in its order, with unique names");
inline constexpr std::size_t kSafetyStateCount = std::size(kSafetyStates);
inline constexpr auto kSafetyStateNames = names_of(kSafetyStates);

constexpr const SafetyStateInfo& safety_state_info(SafetyState s) noexcept { return row_of(kSafetyStates, s); }
constexpr const char* to_string(SafetyState s) noexcept { return name_of(kSafetyStates, s); }
constexpr std::optional<SafetyState> safety_state_from(std::string_view name) noexcept {
  return value_named(kSafetyStates, name);
}
constexpr bool is_fault(SafetyState s) noexcept { return safety_state_info(s).fault; }
constexpr bool is_latched(SafetyState s) noexcept { return safety_state_info(s).latched; }

struct SafetyParams {
  double pump_max_m3_s{2.0e-4};
  double level_high_high_m{0.6};
  std::int64_t sensor_timeout_ns{100'000'000};
  std::uint32_t recovery_samples{10};
};

struct SafetyInput {
  std::int64_t now_ns{0};
  double level_m{0.0};
  std::int64_t sample_stamp_ns{0};
  bool sample_valid{false};
  bool have_sample{false}; // the driver has delivered at least one sample
  bool new_sample{false};  // the driver delivered a sample this cycle
  bool driver_available{true};  // false: bus off, error passive, interface gone
  bool bus_babbling{false};      // true: a node floods the sensor's ID (samples cannot be trusted)
  double requested_flow_m3_s{0.0};
  // The diagnosis's verdicts (diagnosis.hpp), this cycle.
  SensorVerdict sensor_verdict{SensorVerdict::ok};
  bool pump_reported_fault{false};       // PumpStatus carries fault bits of the pump's own
  bool pump_status_missing{false};       // required, and missing or stale
  bool foreign_commander{false};         // another node commands the pump on tankd's ID
  bool pump_timeout_too_long{false};     // the pump reports a command timeout above kMaxPumpCommandTimeoutMs
  bool fault_stop{false};                // an isolated class whose reaction is stop
  bool accommodation_limit{false};
  bool accommodation_impossible{false};
};

struct SafetyDecision {
  double flow_m3_s{0.0};
  SafetyState state{SafetyState::startup};
  bool safe{true};     // flow forced to 0 by the safety layer
  bool changed{false}; // state differs from the previous cycle
  bool clamped{false}; // requested flow was outside [0, q_max]
};

class SafetyLayer {
 public:
  explicit SafetyLayer(const SafetyParams& p) noexcept : p_(p) {}

  void set_params(const SafetyParams& p) noexcept { p_ = p; }
  const SafetyParams& params() const noexcept { return p_; }
  SafetyState state() const noexcept { return state_; }

  // Latches the stopped state: flow 0 from now on.
  void stop() noexcept { state_ = SafetyState::stopped; }

  // The operator's acknowledgement of a latched state: it is released, and
  // the next cycle judges afresh (a cause still present latches again).
  // False when nothing was latched.
  bool acknowledge() noexcept {
    if (!is_latched(latched_)) return false;
    latched_ = SafetyState::running;
    return true;
  }
  SafetyState latched() const noexcept { return latched_; }

  SafetyDecision step(const SafetyInput& in) noexcept {
    SafetyDecision d;
    const SafetyState before = state_;
    if (state_ != SafetyState::stopped) state_ = next_state(in);
    d.state = state_;
    d.changed = state_ != before;
    if (safety_state_info(state_).flow == SafetyFlow::requested) {
      const double req = in.requested_flow_m3_s;
      const double clamped = std::isfinite(req) ? std::clamp(req, 0.0, p_.pump_max_m3_s) : 0.0;
      d.clamped = clamped != req;
      d.flow_m3_s = clamped;
      d.safe = false;
    }
    return d;
  }

 private:
  // The fault the current sample shows, if any.
  SafetyState detect(const SafetyInput& in) const noexcept {
    if (!in.driver_available) return SafetyState::driver_fault;
    if (in.bus_babbling) return SafetyState::babbling;
    // Another commander drives the pump whatever tankd sends: it outranks
    // every sample-based state. Latched: it may come back, and the operator
    // must find it.
    if (in.foreign_commander || latched_ == SafetyState::foreign_commander) return SafetyState::foreign_commander;
    // A condemned sensor is not trusted to show anything, an overflow included.
    if (is_latched(latched_) && sensor_latch(latched_)) return latched_;
    if (!in.have_sample) return SafetyState::startup;
    if (in.now_ns - in.sample_stamp_ns > p_.sensor_timeout_ns) return SafetyState::sensor_timeout;
    if (!in.sample_valid) return SafetyState::sensor_invalid;
    if (!std::isfinite(in.level_m)) return SafetyState::sensor_nan;
    switch (in.sensor_verdict) {
      case SensorVerdict::ok: break;
      case SensorVerdict::jump: return SafetyState::sensor_jump;
      case SensorVerdict::flatline: return SafetyState::sensor_flatline;
      case SensorVerdict::implausible: return SafetyState::sensor_implausible;
    }
    if (in.level_m >= p_.level_high_high_m) return SafetyState::high_high;
    // The other latches stand behind a trusted overflow: the tank's state is what the operator must see.
    if (is_latched(latched_)) return latched_;
    if (in.pump_reported_fault) return SafetyState::pump_fault;
    if (in.pump_timeout_too_long) return SafetyState::pump_timeout_too_long;
    if (in.pump_status_missing) return SafetyState::pump_status_missing;
    if (in.fault_stop) return SafetyState::fault_stop;
    if (in.accommodation_limit) return SafetyState::accommodation_limit;
    if (in.accommodation_impossible) return SafetyState::accommodation_impossible;
    return SafetyState::running;
  }

  SafetyState next_state(const SafetyInput& in) noexcept {
    const SafetyState seen = detect(in);
    if (is_latched(seen)) {
      latched_ = seen;
      good_in_a_row_ = 0;
      return seen;
    }
    // accommodation_impossible lets the law's flow through: it is an alarm,
    // left as soon as its cause is gone.
    if (seen == SafetyState::accommodation_impossible) {
      good_in_a_row_ = 0;
      return state_ == SafetyState::startup ? SafetyState::startup : seen;
    }
    if (seen != SafetyState::running) {
      good_in_a_row_ = 0;
      // Before the first valid sample we stay in startup, whatever the cause.
      if (state_ == SafetyState::startup && seen != SafetyState::high_high && seen != SafetyState::babbling) {
        return SafetyState::startup;
      }
      return seen;
    }
    // A good sample. From startup the first one is enough (there was no fault
    // to recover from); from a fault, wait for recovery_samples in a row.
    if (state_ == SafetyState::startup || state_ == SafetyState::running) return SafetyState::running;
    if (in.new_sample) ++good_in_a_row_;
    if (good_in_a_row_ >= p_.recovery_samples) {
      good_in_a_row_ = 0;
      return SafetyState::running;
    }
    return state_;
  }

  static constexpr bool sensor_latch(SafetyState s) noexcept {
    return s == SafetyState::sensor_jump || s == SafetyState::sensor_flatline || s == SafetyState::sensor_implausible;
  }

  SafetyParams p_;
  SafetyState state_{SafetyState::startup};
  SafetyState latched_{SafetyState::running};  // a latched state, or running for none
  std::uint32_t good_in_a_row_{0};
};

}  // namespace tank::control
