// The plant faults of a scenario (config::FaultSpec) as the plant library
// evaluates them: which are active at a plant time, and their combined effect
// on the plant (eq. 40 with the additive fault F) and on the sensor.
#pragma once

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

constexpr FaultMask kSensorFaults = fault_bit(config::FaultType::sensor_silence) |
                                    fault_bit(config::FaultType::sensor_invalid) |
                                    fault_bit(config::FaultType::sensor_nan);

// The combined effect of the faults active at one instant.
struct FaultState {
  double alpha{1.0};          // product of active loss-of-effectiveness factors
  double leak_area_m2{0.0};   // sum of active leak areas (S_o2)
  double additive_m3_s{0.0};  // sum of active additive faults (F)
  FaultMask active{0};

  // Two sets of faults at once: the alphas multiply, leak areas and F add.
  friend FaultState operator+(const FaultState& a, const FaultState& b) noexcept {
    return FaultState{a.alpha * b.alpha, a.leak_area_m2 + b.leak_area_m2, a.additive_m3_s + b.additive_m3_s,
                      static_cast<FaultMask>(a.active | b.active)};
  }
};

// The effect of one active fault `f` at plant time `t_s` (its plant-side
// part; the sensor faults only set their bit and act in SensorModel).
inline void apply(const config::FaultSpec& f, double t_s, FaultState& s) noexcept {
  s.active |= fault_bit(f.type);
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
    case config::FaultType::sensor_nan: break;
  }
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
