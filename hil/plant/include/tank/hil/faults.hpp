// The plant faults of a scenario (config::FaultSpec) as the plant library
// evaluates them: which are active at a plant time, and their combined effect
// on the plant (eq. 40 with the additive fault F) and on the sensor.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "tank/config/faults.hpp"

namespace tank::hil {

using config::fault_bit;
using config::FaultMask;

constexpr FaultMask kSensorFaults = static_cast<FaultMask>(
    fault_bit(config::FaultType::sensor_silence) | fault_bit(config::FaultType::sensor_invalid) |
    fault_bit(config::FaultType::sensor_nan) | fault_bit(config::FaultType::sensor_stuck) |
    fault_bit(config::FaultType::sensor_bias) | fault_bit(config::FaultType::sensor_drift) |
    fault_bit(config::FaultType::sensor_spike) | fault_bit(config::FaultType::sensor_noise));

// Periods of a periodic fault within which an instant counts as reached
// (rounding of t = k h).
constexpr double kInstantTolerance = 1.0e-9;

// The pump's own fault bits (PumpStatus byte 4) that the simulated pump sets.
constexpr std::uint8_t kPumpFaultOvertemperature = 0x01;  // pump_alarm

// The combined effect of the faults active at one instant.
struct FaultState {
  double alpha{1.0};          // product of active loss-of-effectiveness factors
  double leak_area_m2{0.0};   // sum of active leak areas (S_o2)
  double additive_m3_s{0.0};  // sum of active additive faults (F)
  // The level sensor (SensorModel): bias + drift, the outliers' amplitude and
  // how many outlier instants the active sensor_spike faults have passed (a
  // reading is an outlier when this count moved since the previous reading).
  double sensor_offset_m{0.0};
  double spike_m{0.0};
  std::uint64_t spike_ticks{0};
  double sensor_noise_var_m2{0.0};  // sensor_noise: the variances of the active ones add
  // The pump (PumpModel): stopped (pump_dead, pump_alarm) wins over stuck;
  // several pump_stuck: the largest flow.
  bool pump_stopped{false};
  double pump_stuck_m3_s{-1.0};  // < 0: not stuck
  double flow_report_offset_m3_s{0.0};
  std::uint8_t pump_fault_bits{0};
  FaultMask active{0};

  // Two sets of faults at once: the alphas multiply, leak areas, F and the
  // offsets add.
  friend FaultState operator+(const FaultState& a, const FaultState& b) noexcept {
    FaultState s;
    s.alpha = a.alpha * b.alpha;
    s.leak_area_m2 = a.leak_area_m2 + b.leak_area_m2;
    s.additive_m3_s = a.additive_m3_s + b.additive_m3_s;
    s.sensor_offset_m = a.sensor_offset_m + b.sensor_offset_m;
    s.spike_m = a.spike_m + b.spike_m;
    s.spike_ticks = a.spike_ticks + b.spike_ticks;
    s.sensor_noise_var_m2 = a.sensor_noise_var_m2 + b.sensor_noise_var_m2;
    s.pump_stopped = a.pump_stopped || b.pump_stopped;
    s.pump_stuck_m3_s = std::max(a.pump_stuck_m3_s, b.pump_stuck_m3_s);
    s.flow_report_offset_m3_s = a.flow_report_offset_m3_s + b.flow_report_offset_m3_s;
    s.pump_fault_bits = static_cast<std::uint8_t>(a.pump_fault_bits | b.pump_fault_bits);
    s.active = static_cast<FaultMask>(a.active | b.active);
    return s;
  }
};

// The effect of one active fault `f` at plant time `t_s`. The plant reads
// alpha, the leak and F (eq. 40); SensorModel the sensor fields and bits;
// PumpModel / pump_output_m3_s the pump fields.
inline void apply(const config::FaultSpec& f, double t_s, FaultState& s) noexcept {
  s.active = static_cast<FaultMask>(s.active | fault_bit(f.type));
  switch (f.type) {
    case config::FaultType::loss_of_effectiveness: s.alpha *= f.alpha; break;
    case config::FaultType::leak: s.leak_area_m2 += f.area_m2; break;
    case config::FaultType::additive:
      s.additive_m3_s += f.period_s > 0.0
                             ? f.amplitude_m3_s * std::sin(2.0 * std::numbers::pi * (t_s - f.start_s) / f.period_s)
                             : f.amplitude_m3_s;
      break;
    case config::FaultType::sensor_silence:
    case config::FaultType::sensor_invalid:
    case config::FaultType::sensor_nan:
    case config::FaultType::sensor_stuck: break;
    case config::FaultType::sensor_bias: s.sensor_offset_m += f.offset_m; break;
    case config::FaultType::sensor_drift: s.sensor_offset_m += f.rate_m_s * (t_s - f.start_s); break;
    case config::FaultType::sensor_spike:
      s.spike_m += f.amplitude_m;
      // Outlier instants start_s + k period_s passed so far (k = 0 at start_s);
      // kInstantTolerance: t = 0.3 on a 10 ms grid must reach the instant 0.1 + 2 x 0.1.
      s.spike_ticks += f.period_s > 0.0 ? static_cast<std::uint64_t>(
                                              std::floor((t_s - f.start_s) / f.period_s + kInstantTolerance)) + 1
                                        : 1;
      break;
    case config::FaultType::sensor_noise: s.sensor_noise_var_m2 += f.noise_m * f.noise_m; break;
    case config::FaultType::pump_dead: s.pump_stopped = true; break;
    case config::FaultType::pump_stuck: s.pump_stuck_m3_s = std::max(s.pump_stuck_m3_s, f.flow_m3_s); break;
    case config::FaultType::flow_sensor_bias: s.flow_report_offset_m3_s += f.offset_m3_s; break;
    case config::FaultType::pump_alarm:
      s.pump_stopped = true;
      s.pump_fault_bits = static_cast<std::uint8_t>(s.pump_fault_bits | kPumpFaultOvertemperature);
      break;
  }
}

// What the pump puts into the pipe when told `q_cmd_m3_s` (already clamped
// to [0, q_max]) under `s`: 0 when stopped (pump_dead, pump_alarm), the stuck
// flow when stuck (also when told 0), else the command. The pipe's delay
// and eq. 40's alpha and F act after this, as before.
constexpr double pump_output_m3_s(double q_cmd_m3_s, const FaultState& s) noexcept {
  if (s.pump_stopped) return 0.0;
  if (s.pump_stuck_m3_s >= 0.0) return s.pump_stuck_m3_s;
  return q_cmd_m3_s;
}

// Evaluates a list of at most kMaxFaults faults. Fixed capacity: adding,
// clearing and evaluating never allocate, so the RT loop may do them.
class FaultSchedule {
 public:
  FaultSchedule() = default;
  // Throws std::invalid_argument when there are more than kMaxFaults.
  explicit FaultSchedule(const std::vector<config::FaultSpec>& faults) {
    if (faults.size() > config::kMaxFaults) {
      throw std::invalid_argument("fault schedule: at most " + std::to_string(config::kMaxFaults) + " faults, got " +
                                  std::to_string(faults.size()));
    }
    for (const auto& f : faults) add(f);
  }

  // False (and nothing changes) when full.
  bool add(const config::FaultSpec& f) noexcept {
    if (count_ == faults_.size()) return false;
    faults_[count_++] = f;
    return true;
  }
  void clear() noexcept { count_ = 0; }
  std::size_t size() const noexcept { return count_; }
  const config::FaultSpec& operator[](std::size_t i) const noexcept { return faults_[i]; }

  FaultState at(double t_s) const noexcept {
    FaultState s;
    for (std::size_t i = 0; i < count_; ++i) {
      if (faults_[i].active_at(t_s)) apply(faults_[i], t_s, s);
    }
    return s;
  }

 private:
  std::array<config::FaultSpec, config::kMaxFaults> faults_{};
  std::size_t count_{0};
};

}  // namespace tank::hil
