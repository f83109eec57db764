// The simulated level sensor, one model for every simulated rig (tank-sim's
// closed loop, tankd's sim driver, tank-plant on CAN): additive Gaussian
// noise (sim.sensor_noise_m, sim.seed) and the sensor faults.
//
//   sensor_silence  no sample at all
//   sensor_invalid  the sample is flagged invalid by the sensor
//   sensor_nan      the sample's value is NaN (flagged valid)
//   sensor_bias     the value + offset_m
//   sensor_drift    the value + rate_m_s (t - start_s)
//   sensor_spike    the first reading at or after start_s + k period_s: the value + amplitude_m
//   sensor_noise    the value + N(0, noise_m^2), drawn from a generator of its own (seed + 1), so
//                   that the base noise sequence is the same with and without the fault
//   sensor_stuck    the value of the first reading under the fault, held exactly
//                   (noise, offsets and spikes included in that first one only)
//
// Each consumer turns a reading into what its sensor delivers: tank-sim's law
// gets NaN for any faulty reading (it has no safety layer), the sim driver
// returns no_new_sample / an invalid / a NaN sample, tank-plant sends no frame
// / a frame with the valid bit cleared (a NaN cannot go on the wire). One noise
// value is drawn per reading, faulty or not, so the noise sequence does not
// depend on the faults. sample() never allocates.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "tank/config/config.hpp"
#include "tank/hil/faults.hpp"

namespace tank::hil {

struct SensorParams {
  double noise_m{0.0};    // standard deviation of the additive noise (0: none)
  std::uint64_t seed{1};  // noise generator seed
};

struct SensorReading {
  bool present{true};        // false under sensor_silence
  bool valid{true};          // false under sensor_invalid
  bool not_a_number{false};  // true under sensor_nan
  double level_m{0.0};       // the true level plus noise (finite whenever the true level is)

  // What a sensor that can send NaN delivers.
  double value_m() const noexcept { return not_a_number ? std::numeric_limits<double>::quiet_NaN() : level_m; }
  // A sample the law may use.
  bool usable() const noexcept { return present && valid && !not_a_number; }
};

class SensorModel {
 public:
  explicit SensorModel(const SensorParams& p)
      : noise_m_(p.noise_m > 0.0 ? p.noise_m : 0.0),
        rng_(p.seed),
        noise_(0.0, noise_m_ > 0.0 ? noise_m_ : 1.0),
        fault_rng_(p.seed + 1) {}

  // A reading of `true_level_m` with the sensor faults of `faults`. Holds
  // state (the stuck value, the last outlier instant): one call per reading.
  SensorReading sample(double true_level_m, const FaultState& faults) noexcept {
    const FaultMask active = faults.active;
    SensorReading r;
    r.level_m = (noise_m_ > 0.0 ? true_level_m + noise_(rng_) : true_level_m) + faults.sensor_offset_m;
    if (faults.sensor_noise_var_m2 > 0.0) r.level_m += std::sqrt(faults.sensor_noise_var_m2) * unit_(fault_rng_);
    // An outlier on the first reading after each outlier instant; the count
    // falls back to 0 when the spikes end, so a later fault starts afresh.
    if (faults.spike_ticks != last_spike_ticks_) {
      if (faults.spike_ticks > last_spike_ticks_) r.level_m += faults.spike_m;
      last_spike_ticks_ = faults.spike_ticks;
    }
    if ((active & fault_bit(config::FaultType::sensor_stuck)) != 0) {
      if (!stuck_) {
        stuck_ = true;
        stuck_level_m_ = r.level_m;
      }
      r.level_m = stuck_level_m_;
    } else {
      stuck_ = false;
    }
    r.present = (active & fault_bit(config::FaultType::sensor_silence)) == 0;
    r.valid = (active & fault_bit(config::FaultType::sensor_invalid)) == 0;
    r.not_a_number = (active & fault_bit(config::FaultType::sensor_nan)) != 0;
    return r;
  }

  double noise_m() const noexcept { return noise_m_; }

 private:
  double noise_m_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_;
  std::mt19937_64 fault_rng_;                      // sensor_noise's own stream
  std::normal_distribution<double> unit_{0.0, 1.0};
  std::uint64_t last_spike_ticks_{0};
  bool stuck_{false};
  double stuck_level_m_{0.0};
};

SensorParams sensor_params_from(const config::Config& c);

}  // namespace tank::hil
