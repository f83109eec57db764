// The faults tankd emulates on a driver that does not simulate the plant
// (experiment.allow_fault_emulation): what software between the controller
// and the rig can do honestly, and nothing more.
//
//   loss_of_effectiveness  the flow command the driver sends, scaled by alpha
//   additive               an offset added to the flow command the driver sends
//                          (constant, or A sin(2 pi (t - start) / period))
//   sensor_bias            an offset added to the level reading before the law
//   sensor_drift           an offset rate (t - start) added to the reading
//   sensor_noise           Gaussian noise of standard deviation noise_m added
//                          to the reading (the caller draws it: this header
//                          says how much, emulated_noise_sd_m)
//
// Everything else (a leak without a leak-valve actuator, a stuck or dead pump,
// sensor silence, ...) needs the plant itself: refused before a start.
//
// Pure: no allocation, no clock (the caller says the time since the
// experiment's start), so that the RT loop may call it every cycle.
#pragma once

#include <cmath>
#include <numbers>
#include <span>

#include "tank/config/faults.hpp"

namespace tank::experiment {

constexpr bool emulable(config::FaultType t) noexcept {
  switch (t) {
    case config::FaultType::loss_of_effectiveness:
    case config::FaultType::additive:
    case config::FaultType::sensor_bias:
    case config::FaultType::sensor_drift:
    case config::FaultType::sensor_noise: return true;
    default: return false;
  }
}

// Why a fault type cannot be emulated, for the refusal.
constexpr const char* why_not_emulable(config::FaultType t) noexcept {
  switch (t) {
    case config::FaultType::leak:
      return "a leak needs a leak-valve actuator on the rig, which tankd does not have";
    case config::FaultType::sensor_silence:
    case config::FaultType::sensor_invalid:
    case config::FaultType::sensor_nan:
    case config::FaultType::sensor_stuck:
    case config::FaultType::sensor_spike:
      return "it is a fault of the sensor itself, which only a simulated plant plays";
    case config::FaultType::pump_dead:
    case config::FaultType::pump_stuck:
    case config::FaultType::flow_sensor_bias:
    case config::FaultType::pump_alarm:
      return "it is a fault of the pump itself, which only a simulated plant plays";
    default: return "it can be emulated";
  }
}

// The pump command the driver is sent for `flow_m3_s`, the command after the
// safety layer, under the emulated faults active at t_s (seconds since the
// experiment's start). Never into the safe state: `safe` (the safety layer's
// flow 0) gives exactly 0, with no offset; otherwise the result is clamped
// to [0, pump_max_m3_s]. `active` gets the bits of the faults in effect.
inline double emulated_pump_flow(std::span<const config::FaultSpec> faults, double t_s, double flow_m3_s, bool safe,
                                 double pump_max_m3_s, config::FaultMask& active) noexcept {
  if (safe) return 0.0;
  double f = flow_m3_s;
  double offset = 0.0;
  for (const config::FaultSpec& spec : faults) {
    if (!spec.active_at(t_s)) continue;
    if (spec.type == config::FaultType::loss_of_effectiveness) {
      f *= spec.alpha;
      active |= config::fault_bit(spec.type);
    } else if (spec.type == config::FaultType::additive) {
      offset += spec.period_s > 0.0
                    ? spec.amplitude_m3_s * std::sin(2.0 * std::numbers::pi * (t_s - spec.start_s) / spec.period_s)
                    : spec.amplitude_m3_s;
      active |= config::fault_bit(spec.type);
    }
  }
  f += offset;
  if (!(f > 0.0)) return 0.0;  // NaN too
  return f < pump_max_m3_s ? f : pump_max_m3_s;
}

// The offset added to the level reading at t_s by the emulated sensor faults.
inline double emulated_level_offset_m(std::span<const config::FaultSpec> faults, double t_s,
                                      config::FaultMask& active) noexcept {
  double offset = 0.0;
  for (const config::FaultSpec& spec : faults) {
    if (!spec.active_at(t_s)) continue;
    if (spec.type == config::FaultType::sensor_bias) {
      offset += spec.offset_m;
      active |= config::fault_bit(spec.type);
    } else if (spec.type == config::FaultType::sensor_drift) {
      offset += spec.rate_m_s * (t_s - spec.start_s);
      active |= config::fault_bit(spec.type);
    }
  }
  return offset;
}

// The standard deviation of the noise the emulated sensor_noise faults add
// to the reading at t_s (their variances add; 0 without one).
inline double emulated_noise_sd_m(std::span<const config::FaultSpec> faults, double t_s,
                                  config::FaultMask& active) noexcept {
  double variance = 0.0;
  for (const config::FaultSpec& spec : faults) {
    if (!spec.active_at(t_s) || spec.type != config::FaultType::sensor_noise) continue;
    variance += spec.noise_m * spec.noise_m;
    active |= config::fault_bit(spec.type);
  }
  return std::sqrt(variance);
}

}  // namespace tank::experiment
