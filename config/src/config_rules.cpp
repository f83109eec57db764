// The rules that span keys (config_rules(), keys.hpp): each with the text
// and the reason the docs show, and its check.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "tank/config/can_bus.hpp"
#include "tank/config/json_reader.hpp"
#include "tank/config/keys.hpp"
#include "tank/config/supervision.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/diagnosis.hpp"

namespace tank::config {

namespace {

// Delay lines hold delay / step samples; beyond this their memory is absurd.
constexpr double kMaxHistorySteps = 1.0e7;

std::string num(double v) { return describe(Json(v)); }

bool can_ids_differ(const Config& c, const std::string& path, Problems& problems) {
  const auto& s = c.driver.socketcan;
  if (s.level_sensor_id == s.pump_command_id || s.level_sensor_id == s.pump_status_id ||
      s.pump_command_id == s.pump_status_id) {
    problems.add(path + ": level_sensor_id, pump_command_id and pump_status_id must differ");
    return false;
  }
  return true;
}

// g(xd) = (1 + A(xd))/S > 0 (eqs. 21-22) on [0, kCheckedLevelMax_m].
// 1 + A(x) > 0 on [0, 2] m for the coefficients `k` of the key `key`.
bool one_plus_a_positive(const std::array<double, 3>& k, const char* key, Problems& problems) {
  auto one_plus_a = [&k](double x) { return 1.0 + k[0] + x * (k[1] + x * k[2]); };
  auto report = [&problems, key](double value, double x) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s give 1 + A(x) = %g <= 0 at x = %g m; g(xd) must stay > 0 on [0, %g] m", key,
                  value, x, kCheckedLevelMax_m);
    problems.add(buf);
  };
  for (int i = 0; i <= 200; ++i) {
    const double x = kCheckedLevelMax_m * i / 200.0;
    if (!(one_plus_a(x) > 0.0)) {
      report(one_plus_a(x), x);
      return false;
    }
  }
  // The grid reports the first level (in 1 cm steps) where g(xd) fails; a
  // narrow dip between grid points is the parabola's minimum, checked exactly.
  if (k[2] > 0.0) {
    const double vertex = -k[1] / (2.0 * k[2]);
    if (vertex > 0.0 && vertex < kCheckedLevelMax_m && !(one_plus_a(vertex) > 0.0)) {
      report(one_plus_a(vertex), vertex);
      return false;
    }
  }
  return true;
}

bool inlet_gain_positive(const Config& c, const std::string&, Problems& problems) {
  return one_plus_a_positive(c.model.tank.inlet_gain_coeffs, "model.inlet_gain_coeffs", problems);
}

// The plant's own coefficients, when sim.plant_model gives them: its inflow
// (q + F)(1 + A(xd)) must not turn negative (eq. 40).
bool plant_inlet_gain_positive(const Config& c, const std::string&, Problems& problems) {
  const auto& k = c.sim.plant_model.inlet_gain_coeffs;
  return !k || one_plus_a_positive(*k, "sim.plant_model.inlet_gain_coeffs", problems);
}

bool plant_delay_history_bounded(const Config& c, const std::string&, Problems& problems) {
  const auto& d = c.sim.plant_model.delay_s;
  if (d && *d > 0.0 && *d / c.sim.step_s > kMaxHistorySteps) {
    problems.add("sim.plant_model.delay_s / sim.step_s must be <= 1e7 (history length), got " +
                 num(*d / c.sim.step_s));
    return false;
  }
  return true;
}

// The controller's histories of the applied flow and the predictions are
// tau_hat long, in steps of the loop (tankd) or of the plant (tank-sim).
bool controller_input_delay_history_bounded(const Config& c, const std::string&, Problems& problems) {
  const double tau_hat = c.control.input_delay_s;
  const double step_s = std::min(c.sim.step_s, c.loop.period_ms * 1e-3);
  if (tau_hat > 0.0 && tau_hat / step_s > kMaxHistorySteps) {
    problems.add("control.input_delay_s / min(sim.step_s, loop.period_ms) must be <= 1e7 (history length), got " +
                 num(tau_hat / step_s));
    return false;
  }
  return true;
}

bool delay_history_bounded(const Config& c, const std::string&, Problems& problems) {
  if (c.model.delay_s > 0.0 && c.model.delay_s / c.sim.step_s > kMaxHistorySteps) {
    problems.add("model.delay_s / sim.step_s must be <= 1e7 (history length), got " +
                 num(c.model.delay_s / c.sim.step_s));
    return false;
  }
  return true;
}

bool setpoint_limits_ordered(const Config& c, const std::string&, Problems& problems) {
  if (!(c.commands.setpoint_min_m < c.commands.setpoint_max_m)) {
    problems.add("control.setpoint_min_m must be < control.setpoint_max_m (" + num(c.commands.setpoint_max_m) +
                 "), got " + num(c.commands.setpoint_min_m));
    return false;
  }
  return true;
}

bool setpoint_within_limits(const Config& c, const std::string&, Problems& problems) {
  if (c.control.setpoint_m < c.commands.setpoint_min_m || c.control.setpoint_m > c.commands.setpoint_max_m) {
    problems.add("control.setpoint_m must be in [control.setpoint_min_m, control.setpoint_max_m] = [" +
                 num(c.commands.setpoint_min_m) + ", " + num(c.commands.setpoint_max_m) + "], got " +
                 num(c.control.setpoint_m));
    return false;
  }
  return true;
}

bool high_high_above_setpoints(const Config& c, const std::string&, Problems& problems) {
  if (!(c.safety.level_high_high_m > c.commands.setpoint_max_m)) {
    problems.add("safety.level_high_high_m must be > control.setpoint_max_m (" + num(c.commands.setpoint_max_m) +
                 "), got " + num(c.safety.level_high_high_m));
    return false;
  }
  return true;
}

bool twin_margin_below_high_high(const Config& c, const std::string&, Problems& problems) {
  if (!(c.diagnosis.twin_margin_m < c.safety.level_high_high_m)) {
    problems.add("diagnosis.twin_margin_m must be < safety.level_high_high_m (" + num(c.safety.level_high_high_m) +
                 "), got " + num(c.diagnosis.twin_margin_m));
    return false;
  }
  return true;
}

bool telemetry_within_loop_rate(const Config& c, const std::string&, Problems& problems) {
  // The tolerance lets 1000/period itself through despite rounding.
  if (c.telemetry.rate_hz > 1000.0 / c.loop.period_ms + 1e-9) {
    problems.add("telemetry.rate_hz must be <= the loop rate 1000/loop.period_ms (" + num(1000.0 / c.loop.period_ms) +
                 " Hz), got " + num(c.telemetry.rate_hz));
    return false;
  }
  return true;
}

bool sensor_timeout_covers_period(const Config& c, const std::string&, Problems& problems) {
  if (c.safety.sensor_timeout_ms < c.loop.period_ms) {
    problems.add("safety.sensor_timeout_ms must be >= loop.period_ms (" + num(c.loop.period_ms) + "), got " +
                 num(c.safety.sensor_timeout_ms));
    return false;
  }
  return true;
}

bool input_delay_history_bounded(const Config& c, const std::string&, Problems& problems) {
  if (c.sim.input_delay_s > 0.0 && c.sim.input_delay_s / c.sim.step_s > kMaxHistorySteps) {
    problems.add("sim.input_delay_s / sim.step_s must be <= 1e7 (history length), got " +
                 num(c.sim.input_delay_s / c.sim.step_s));
    return false;
  }
  return true;
}

bool listen_address_valid(const Config& c, const std::string& path, Problems& problems) {
  // A string of the wrong length has been reported by its key already.
  const std::size_t n = c.monitor.listen.size();
  if (n >= 3 && n <= 64 && !parse_listen_address(c.monitor.listen)) {
    problems.add(path + ".listen must be HOST:PORT with a numeric IPv4 address or a bracketed IPv6 one and a port "
                        "0-65535 (e.g. \"127.0.0.1:9478\", \"[::1]:9478\"), got " +
                 describe(Json(c.monitor.listen)));
    return false;
  }
  return true;
}

bool rx_bound_covers_the_bus(const Config& c, const std::string&, Problems& problems) {
  const auto& s = c.driver.socketcan;
  const std::uint32_t capacity = can_frames_in(c.loop.period_ms * 1e-3, s.bitrate_bps);
  if (s.max_rx_per_cycle != 0 && s.max_rx_per_cycle < capacity) {
    problems.add("driver.socketcan.max_rx_per_cycle must be 0 (derived: " +
                 std::to_string(derived_rx_bound(c.loop.period_ms * 1e-3, s.bitrate_bps)) + ") or >= " +
                 std::to_string(capacity) + ", the 8-byte frames a " + std::to_string(s.bitrate_bps) +
                 " bit/s bus (driver.socketcan.bitrate_bps) carries in one loop.period_ms (" + num(c.loop.period_ms) +
                 " ms), got " + std::to_string(s.max_rx_per_cycle));
    return false;
  }
  return true;
}

bool babble_rate_below_the_bus(const Config& c, const std::string&, Problems& problems) {
  const auto& s = c.driver.socketcan;
  const double threshold_hz = s.babble_rate_factor * c.plant.sensor_rate_hz;
  const double bus_hz = static_cast<double>(s.bitrate_bps) / kCanFrameBitsShortest8;
  if (!(threshold_hz < bus_hz)) {
    problems.add("driver.socketcan.babble_rate_factor x plant.sensor_rate_hz (" + num(threshold_hz) +
                 " frames/s) must be below the 8-byte frames a " + std::to_string(s.bitrate_bps) +
                 " bit/s bus carries (" + num(std::floor(bus_hz)) +
                 " frames/s), or a babbling node could never be told from the sensor, got babble_rate_factor " +
                 num(s.babble_rate_factor));
    return false;
  }
  return true;
}

// The controller on tankd's grid (one step per loop.period_ms): the same
// checks its constructor and try_set_params make (TankController::validate,
// grid_check), so that a file the reader accepts is one the loop starts with
// and a reload the reader accepts is one the loop applies.
bool controller_accepts_loop_grid(const Config& c, const std::string&, Problems& problems) {
  const double step_s = c.loop.period_ms * 1e-3;
  try {
    control::TankController::validate(c.control);
  } catch (const std::invalid_argument& e) {
    problems.add(std::string("control: ") + e.what());  // the key ranges make this unreachable; the law's own words
    return false;
  }
  const control::TankController::GridCheck g = control::TankController::grid_check(c.control, step_s);
  if (!g.observer_ok) {
    const std::string w =
        c.control.active.observer_bandwidth_rad_s
            ? "control.active.observer_bandwidth_rad_s (" + num(g.observer_bandwidth_rad_s) + " rad/s)"
            : "the observer bandwidth the rule derives from control.input_delay_s (" + num(c.control.input_delay_s) +
                  " s), " + num(g.observer_bandwidth_rad_s) + " rad/s,";
    problems.add(w + " x loop.period_ms (" + num(c.loop.period_ms) + " ms) must be < 1, got " +
                 num(g.observer_bandwidth_rad_s * step_s) + "; lower control.active.observer_bandwidth_rad_s below " +
                 num(1.0 / step_s) + " rad/s or shorten loop.period_ms");
    return false;
  }
  if (!g.detector_ok) {
    problems.add("control.active.detect_threshold_m_s, detect_hold_s and sensor_noise_m give an invalid fault "
                 "detector at loop.period_ms (" + num(c.loop.period_ms) + " ms): threshold " +
                 num(g.detector.threshold_m_s) + " m/s, hold " + num(g.detector.hold_s) + " s, warm-up " +
                 num(g.detector.warmup_s) + " s (need threshold > 0, hold >= 0, warm-up >= 0)");
    return false;
  }
  return true;
}

// The fault diagnosis on tankd's grid: Diagnoser::design() is what its
// constructor runs first, and it throws exactly when the constructor would.
bool diagnosis_accepts_loop_grid(const Config& c, const std::string&, Problems& problems) {
  const double step_s = c.loop.period_ms * 1e-3;
  // The pump's reporting mode is the driver's; the design does not depend on it.
  const control::DiagnosisParams p = diagnosis_params_from(c, step_s, control::PumpStatusMode::optional);
  if (!control::ExtendedStateObserver<1>::bandwidth_ok(p.observer_bandwidth_rad_s, step_s)) {
    problems.add("loop.period_ms must be < " + num(1000.0 / p.observer_bandwidth_rad_s) +
                 " ms: the diagnosis's mass-balance observer (bandwidth " + num(p.observer_bandwidth_rad_s) +
                 " rad/s) needs bandwidth x period < 1, got " + num(c.loop.period_ms) + " ms");
    return false;
  }
  try {
    (void)control::Diagnoser::design(control::TankModel(c.model.tank), p);
  } catch (const std::invalid_argument& e) {
    problems.add("the fault diagnosis rejects this configuration at loop.period_ms (" + num(c.loop.period_ms) +
                 " ms), control.active.sensor_noise_m (" + num(c.control.active.sensor_noise_m) +
                 " m) and diagnosis.*: " + e.what());
    return false;
  }
  return true;
}

// clang-format off
const std::vector<ConfigRule>& rule_table() {
  static const std::vector<ConfigRule> rules{
      {.section = "driver.socketcan",
       .keys = {"driver.socketcan.level_sensor_id", "driver.socketcan.pump_command_id",
                "driver.socketcan.pump_status_id"},
       .text = "level_sensor_id, pump_command_id and pump_status_id differ",
       .why = "each frame must be told apart by its ID alone",
       .check = can_ids_differ},
      {.section = "monitor",
       .keys = {"monitor.listen"},
       .text = "a numeric IPv4 HOST:PORT or [IPv6]:PORT, port 0-65535",
       .why = "the address is bound as written: no name lookup in the monitor",
       .check = listen_address_valid},
      // The whole-config rules, in the order their problems are reported.
      {.section = "",
       .keys = {"model.inlet_gain_coeffs"},
       .text = "1 + A(x) > 0 for 0 <= x <= 2 m",
       .why = "g(xd) = (1 + A(xd))/S (eq. 22) must stay > 0 for the nominal law (eq. 37) to be defined; checked "
              "at every cm and exactly at the parabola's minimum",
       .check = inlet_gain_positive},
      {.section = "",
       .keys = {"model.delay_s", "sim.step_s"},
       .text = "model.delay_s / sim.step_s <= 1e7",
       .why = "the length of the controller's and the plant's history of x(t - d), in steps",
       .check = delay_history_bounded},
      {.section = "",
       .keys = {"control.setpoint_min_m", "control.setpoint_max_m"},
       .text = "control.setpoint_min_m < control.setpoint_max_m",
       .why = "the setpoint limits must leave a range",
       .check = setpoint_limits_ordered},
      {.section = "",
       .keys = {"control.setpoint_m"},
       .text = "control.setpoint_min_m <= control.setpoint_m <= control.setpoint_max_m",
       .why = "the configured setpoint obeys the limits set_setpoint is held to (checked when the limits are "
              "ordered)",
       .only_if_previous_holds = true,
       .check = setpoint_within_limits},
      {.section = "",
       .keys = {"safety.level_high_high_m", "control.setpoint_max_m"},
       .text = "safety.level_high_high_m > control.setpoint_max_m",
       .why = "no allowed setpoint may sit at or above the overflow trip",
       .check = high_high_above_setpoints},
      {.section = "",
       .keys = {"telemetry.rate_hz", "loop.period_ms"},
       .text = "telemetry.rate_hz <= 1000 / loop.period_ms",
       .why = "telemetry goes out every N-th cycle of the loop, never faster than it",
       .check = telemetry_within_loop_rate},
      {.section = "",
       .keys = {"safety.sensor_timeout_ms", "loop.period_ms"},
       .text = "safety.sensor_timeout_ms >= loop.period_ms",
       .why = "a timeout shorter than one cycle would fault on every sample",
       .check = sensor_timeout_covers_period},
      {.section = "",
       .keys = {"sim.input_delay_s", "sim.step_s"},
       .text = "sim.input_delay_s / sim.step_s <= 1e7",
       .why = "the length of the plant's history of the pump flow q(t - tau), in steps",
       .check = input_delay_history_bounded},
      {.section = "",
       .keys = {"control.input_delay_s"},
       .text = "control.input_delay_s / min(sim.step_s, loop.period_ms / 1000) <= 1e7",
       .why = "the length of the controller's histories of the applied flow and of its predictions, in steps",
       .check = controller_input_delay_history_bounded},
      {.section = "",
       .keys = {"sim.plant_model.inlet_gain_coeffs"},
       .text = "1 + A(x) > 0 for 0 <= x <= 2 m",
       .why = "the plant's inflow (q + F)(1 + A(xd)) (eq. 40) must not turn negative",
       .check = plant_inlet_gain_positive},
      {.section = "",
       .keys = {"sim.plant_model.delay_s", "sim.step_s"},
       .text = "sim.plant_model.delay_s / sim.step_s <= 1e7",
       .why = "the length of the plant's history of x(t - d), in steps",
       .check = plant_delay_history_bounded},
      {.section = "",
       .keys = {"driver.socketcan.max_rx_per_cycle", "driver.socketcan.bitrate_bps", "loop.period_ms"},
       .text = "driver.socketcan.max_rx_per_cycle = 0 or >= ceil(loop.period_ms x bitrate_bps / 111 bits)",
       .why = "a real bus must never outrun the driver's drain, or the newest sample would be left queued; 111 "
              "bits is the shortest 8-byte frame (docs/protocols.md)",
       .check = rx_bound_covers_the_bus},
      {.section = "",
       .keys = {"driver.socketcan.babble_rate_factor", "plant.sensor_rate_hz", "driver.socketcan.bitrate_bps"},
       .text = "babble_rate_factor x plant.sensor_rate_hz < bitrate_bps / 111 bits",
       .why = "the babbling threshold must be a rate the bus can carry, or the detector could never trip on it",
       .check = babble_rate_below_the_bus},
      {.section = "",
       .keys = {"diagnosis.twin_margin_m", "safety.level_high_high_m"},
       .text = "diagnosis.twin_margin_m < safety.level_high_high_m",
       .why = "the accommodation limit safety.level_high_high_m - twin_margin_m must be a level above the floor",
       .check = twin_margin_below_high_high},
      {.section = "",
       .keys = {"control.active.observer_bandwidth_rad_s", "control.input_delay_s", "loop.period_ms"},
       .text = "w x loop.period_ms / 1000 < 1, w = control.active.observer_bandwidth_rad_s or the rule's from "
               "control.input_delay_s; control.active.detect_* give a valid detector",
       .why = "the observer's double pole 1 - w h (observer.hpp) must stay inside the unit circle without ringing; "
              "the law checks the same on start and on every reload (TankController::grid_check)",
       .check = controller_accepts_loop_grid},
      {.section = "",
       .keys = {"loop.period_ms"},
       .text = "loop.period_ms < 1000 ms / the diagnosis's observer bandwidth (1 rad/s); the diagnosis's design "
               "is valid",
       .why = "the mass-balance observer of the diagnosis has the same pole condition as the law's "
              "(Diagnoser::design, which tankd runs on start)",
       .check = diagnosis_accepts_loop_grid},
  };
  return rules;
}
// clang-format on

}  // namespace

std::span<const ConfigRule> config_rules() { return rule_table(); }

}  // namespace tank::config
