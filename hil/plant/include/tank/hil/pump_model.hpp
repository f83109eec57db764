// The simulated pump's report of its delivered flow, one model for every
// simulated rig (tank-sim, tankd's sim driver, tank-plant's PumpStatus).
//
// What the pump puts into the pipe is pump_output_m3_s() (faults.hpp): the
// command, 0 under pump_dead / pump_alarm, flow_m3_s under pump_stuck. The
// pump's actual output is that flow with the pump's own faults, as eq. 40's
// inflow term has them:
//
//   delivered = alpha max(q_pump + F, 0)
//
// (loss_of_effectiveness and additive are the pump's faults and show in its
// flow; a leak is the tank's and does not). The tank sees it tau later, in
// Plant::rate_m_s. The report is
//
//   reported = max(delivered + flow_sensor_bias offset + N(0, flow_noise^2), 0)
//
// with the pump's own fault bits (pump_alarm: overtemperature). One noise
// value is drawn per report, so the sequence does not depend on the faults;
// the generator's seed is derived from sim.seed, a stream of its own beside
// the level sensor's. report() never allocates.
#pragma once

#include <algorithm>
#include <cstdint>
#include <random>

#include "tank/config/config.hpp"
#include "tank/hil/faults.hpp"

namespace tank::hil {

struct PumpParams {
  double noise_m3_s{0.0};  // standard deviation of the reported flow's noise (sim.flow_noise_m3_s)
  std::uint64_t seed{1};   // sim.seed; the pump's stream is derived from it
  bool reports{true};      // plant.pump_reports_flow: the rig's pump sends / is measured at all
};

PumpParams pump_params_from(const config::Config& c);

struct PumpReport {
  double delivered_m3_s{0.0};  // the pump's actual output (before the pipe)
  double reported_m3_s{0.0};   // what it reports: delivered + bias + noise, >= 0
  std::uint8_t fault_bits{0};  // the pump's own fault bits (0: none)
};

class PumpModel {
 public:
  explicit PumpModel(const PumpParams& p)
      : noise_m3_s_(p.noise_m3_s > 0.0 ? p.noise_m3_s : 0.0),
        reports_(p.reports),
        rng_(stream_seed(p.seed)),
        noise_(0.0, noise_m3_s_ > 0.0 ? noise_m3_s_ : 1.0) {}

  // The pump's output and report when told `q_cmd_m3_s` (clamped to
  // [0, q_max]) under `faults`: the pump faults replace it first
  // (pump_output_m3_s, which may also be given its result: it is
  // idempotent). One call per report.
  PumpReport report(double q_cmd_m3_s, const FaultState& faults) noexcept {
    PumpReport r;
    const double q_pump_m3_s = pump_output_m3_s(q_cmd_m3_s, faults);
    r.delivered_m3_s = faults.alpha * std::max(q_pump_m3_s + faults.additive_m3_s, 0.0);
    const double noise_m3_s = noise_m3_s_ > 0.0 ? noise_(rng_) : 0.0;
    r.reported_m3_s = std::max(r.delivered_m3_s + faults.flow_report_offset_m3_s + noise_m3_s, 0.0);
    r.fault_bits = faults.pump_fault_bits;
    return r;
  }

  bool reports() const noexcept { return reports_; }
  double noise_m3_s() const noexcept { return noise_m3_s_; }

  // The pump's generator seed from sim.seed: a different stream from the
  // level sensor's (which is seeded with sim.seed itself).
  static std::uint64_t stream_seed(std::uint64_t seed) noexcept { return seed ^ 0x70756D70'5F666C6FULL; }

 private:
  double noise_m3_s_;
  bool reports_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_;
};

}  // namespace tank::hil
