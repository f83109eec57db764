// The faults a scenario plays (config/scenarios/*.json) and the bus faults
// tank-plant injects, as plain data. Light on purpose (no JSON, no config):
// the driver interface and the plant need these types and nothing else.
//
// Their names, parameters and one-line effects are rows of the fault tables
// in tank/config/fault_table.hpp, which drive the scenario reader, to_string
// and the docs. Adding a fault type: its enum value here (and the count),
// its parameter field in FaultSpec if it has one, its row in the table, its
// effect in the plant library (hil/), a test.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace tank::config {

enum class FaultType : std::uint8_t {
  loss_of_effectiveness,
  leak,
  additive,
  // Sensor faults (the simulated level sensor): no samples, samples flagged
  // invalid, samples that are NaN.
  sensor_silence,
  sensor_invalid,
  sensor_nan,
  // Sensor faults on the value: held, offset, drifting, outliers, noisier.
  sensor_stuck,
  sensor_bias,
  sensor_drift,
  sensor_spike,
  // Pump faults (the simulated pump, hil/plant's PumpModel): stopped, stuck at
  // a flow, a wrong flow report, an alarm of its own.
  pump_dead,
  pump_stuck,
  flow_sensor_bias,
  pump_alarm,
  // A sensor fault on the value (after the pump's, so that the earlier
  // types keep their values): extra Gaussian noise on the reading.
  sensor_noise,
};
constexpr std::size_t kFaultTypeCount = 15;
constexpr std::size_t kMaxFaults = 32;  // per scenario, and injected at run time

const char* to_string(FaultType t) noexcept;

// A set of fault types, a bit per FaultType value (which plant faults are
// active: the plant library's FaultState, telemetry's `faults`).
using FaultMask = std::uint16_t;
static_assert(kFaultTypeCount <= 8 * sizeof(FaultMask), "FaultMask has a bit per fault type");
constexpr FaultMask fault_bit(FaultType t) noexcept { return static_cast<FaultMask>(1U << static_cast<unsigned>(t)); }

// One fault, active for start_s <= t < end_s.
struct FaultSpec {
  FaultType type{FaultType::loss_of_effectiveness};
  double start_s{0.0};
  double end_s{std::numeric_limits<double>::infinity()};
  double alpha{1.0};           // loss_of_effectiveness: remaining effectiveness, (0, 1]
  double area_m2{0.0};         // leak: S_o2
  double amplitude_m3_s{0.0};  // additive: F amplitude
  double period_s{0.0};        // additive: 0 = constant F, else F = A sin(2 pi (t - start) / period);
                               // sensor_spike: time between two outliers
  double offset_m{0.0};        // sensor_bias: added to the reading
  double rate_m_s{0.0};        // sensor_drift: the reading drifts by rate (t - start)
  double amplitude_m{0.0};     // sensor_spike: an outlier's offset
  double flow_m3_s{0.0};       // pump_stuck: what the pump delivers whatever it is told
  double offset_m3_s{0.0};     // flow_sensor_bias: added to the pump's reported flow
  double noise_m{0.0};         // sensor_noise: standard deviation of the noise added to the reading

  bool active_at(double t_s) const noexcept { return t_s >= start_s && t_s < end_s; }
};

// Faults that tank-plant injects on the CAN bus (HIL tests), active for
// start_s <= t < end_s of the plant's time.
enum class BusFaultType : std::uint8_t {
  drop,            // LevelSensor frames not sent
  bad_crc,         // CRC byte wrong
  repeat_counter,  // the rolling counter does not advance
  skip_counter,    // the counter jumps by 2
  wrong_dlc,       // DLC 7 instead of 8
  foreign_id,      // an extra LevelSensor-like frame on another ID (insertion)
  error_passive,   // error frames: controller error-passive
  bus_off,         // error frames: bus-off
};
constexpr std::size_t kBusFaultTypeCount = 8;
const char* to_string(BusFaultType t) noexcept;

struct BusFaultSpec {
  BusFaultType type{BusFaultType::drop};
  double start_s{0.0};
  double end_s{std::numeric_limits<double>::infinity()};
  bool active_at(double t_s) const noexcept { return t_s >= start_s && t_s < end_s; }
};

struct Scenario {
  std::string name;
  double duration_s{150.0};
  std::vector<FaultSpec> faults;
  std::vector<BusFaultSpec> bus_faults;
  // The file had a non-empty `overrides` object (applied to the config by
  // parse_run; a reader of the faults alone must refuse it, see the sim driver).
  bool has_overrides{false};
};

}  // namespace tank::config
