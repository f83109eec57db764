// Plays an experiment's schedule (experiment.hpp): the setpoint and the law
// in effect at each time since the experiment's start. Both runners use it,
// tank-sim on its simulated clock and tankd's RT loop on the monotonic one,
// so that the twin and the rig follow the same profile to the sample.
//
// No allocation, no clock, no I/O: the caller owns the Experiment (it must
// outlive the player) and says what time it is. Times must not go backwards;
// each call is O(1) amortized (a cursor per list moves forward).
#pragma once

#include <cmath>
#include <cstddef>

#include "tank/config/experiment.hpp"
#include "tank/control/control_mode.hpp"

namespace tank::experiment {

class SchedulePlayer {
 public:
  // What holds before the schedule's first entries: the config's
  // control.setpoint_m and control.mode (experiment.hpp).
  SchedulePlayer(const config::Experiment& experiment, double initial_setpoint_m, control::ControlMode initial_mode) noexcept
      : e_(&experiment), initial_setpoint_m_(initial_setpoint_m), initial_mode_(initial_mode) {}

  struct Now {
    double setpoint_m{0.0};
    control::ControlMode mode{control::ControlMode::nominal};
    // The entry in effect (its index), or -1 before the first one: a
    // setpoint step's metrics window is the time its entry is in effect.
    int setpoint_entry{-1};
    int mode_entry{-1};
  };

  // The schedule at t_s >= the previous call's t_s (seconds from the start).
  Now at(double t_s) noexcept {
    const auto setpoints = e_->setpoints();
    while (next_setpoint_ < setpoints.size() && setpoints[next_setpoint_].at_s <= t_s) ++next_setpoint_;
    const auto modes = e_->mode_switches();
    while (next_mode_ < modes.size() && modes[next_mode_].at_s <= t_s) ++next_mode_;
    Now now;
    now.setpoint_entry = static_cast<int>(next_setpoint_) - 1;
    now.mode_entry = static_cast<int>(next_mode_) - 1;
    now.mode = next_mode_ == 0 ? initial_mode_ : modes[next_mode_ - 1].law;
    if (next_setpoint_ == 0) {
      now.setpoint_m = initial_setpoint_m_;
    } else {
      const std::size_t i = next_setpoint_ - 1;
      const config::SetpointStep& step = setpoints[i];
      // The ramp starts from the setpoint in effect at at_s: the previous
      // entry's (its own ramp has ended by then, which the reader checks).
      const double from_m = i == 0 ? initial_setpoint_m_ : setpoints[i - 1].m;
      const double into_s = t_s - step.at_s;
      now.setpoint_m = step.ramp_s > 0.0 && into_s < step.ramp_s ? from_m + (step.m - from_m) * (into_s / step.ramp_s)
                                                                 : step.m;
    }
    return now;
  }

 private:
  const config::Experiment* e_;
  double initial_setpoint_m_;
  control::ControlMode initial_mode_;
  std::size_t next_setpoint_{0};
  std::size_t next_mode_{0};
};

}  // namespace tank::experiment
