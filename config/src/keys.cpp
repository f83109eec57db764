#include "tank/config/keys.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <type_traits>

#include "tank/config/can_bus.hpp"
#include "tank/config/json_reader.hpp"

namespace tank::config {

namespace {

// The tables below are laid out by hand, a row per key.
// clang-format off

// The field of a Config as a FieldRef (see keys.hpp).
#define TANK_FIELD(member) +[](Config& c) -> auto& { return c.member; }

constexpr std::string_view kDriverTypes[] = {"sim", "socketcan"};  // DriverType's order
static_assert(static_cast<int>(DriverType::sim) == 0 && static_cast<int>(DriverType::socketcan) == 1);

// control.mode's meaning, from the law table's rows: "control law: nominal
// (eq. 37), ftc (...) or active_ftc (...); tank-sim --mode overrides it".
std::string_view control_mode_meaning() {
  static const std::string text = [] {
    std::string s = "control law: ";
    for (std::size_t i = 0; i < std::size(control::kControlModes); ++i) {
      const auto& m = control::kControlModes[i];
      if (i > 0) s += i + 1 == std::size(control::kControlModes) ? " or " : ", ";
      s += std::string(m.name) + " (" + std::string(m.meaning) + ")";
    }
    return s + "; tank-sim --mode overrides it";
  }();
  return text;
}

constexpr long long kMaxCanId = 0x7FF;  // 11-bit standard IDs only
constexpr long long kMinBufferBytes = 4096;
constexpr long long kMaxBufferBytes = 64LL * 1024 * 1024;
// Delay lines hold delay / step samples; beyond this their memory is absurd.
constexpr double kMaxHistorySteps = 1.0e7;

const std::vector<KeySpec>& key_table() {
  static const std::vector<KeySpec> keys{
      // model: the single-tank rig of the paper's section IV-B.
      {.path = "model.tank_area_m2", .unit = "m²", .field = TANK_FIELD(model.tank.tank_area_m2),
       .meaning = "tank cross-section S (eqs. 32-33)", .range = Range::positive()},
      {.path = "model.outlet_area_m2", .unit = "m²", .field = TANK_FIELD(model.tank.outlet_area_m2),
       .meaning = "main outlet S_o1 (eq. 32)", .range = Range::non_negative()},
      {.path = "model.inlet_gain_coeffs", .unit = "", .field = TANK_FIELD(model.tank.inlet_gain_coeffs),
       .meaning = "[c0, c1, c2] of A(xd) = c0 + c1 xd + c2 xd² (eq. 21, identified on the rig)"},
      {.path = "model.gravity_m_s2", .unit = "m/s²", .field = TANK_FIELD(model.tank.gravity_m_s2),
       .meaning = "g0 in Torricelli's law (eq. 29)", .range = Range::positive()},
      {.path = "model.delay_s", .unit = "s", .field = TANK_FIELD(model.delay_s),
       .meaning = "state delay d of the coil: f and g take xd = x(t - d)", .range = Range::closed(0.0, 60.0)},

      // control: the law's parameters, then the command socket's keys.
      {.path = "control.mode", .unit = "", .field = TANK_FIELD(control.mode), .reloadable = true,
       .meaning = control_mode_meaning(), .choices = control::kControlModeNames},
      {.path = "control.setpoint_m", .unit = "m", .field = TANK_FIELD(control.setpoint_m), .reloadable = true,
       .meaning = "setpoint x_ref", .range = Range::closed(0.0, kCheckedLevelMax_m)},
      {.path = "control.gain_k", .unit = "1/s", .field = TANK_FIELD(control.gain_k), .reloadable = true,
       .meaning = "K of the nominal law (eq. 35)", .range = Range::positive()},
      {.path = "control.gamma_gain", .unit = "m²/s", .field = TANK_FIELD(control.gamma_gain), .reloadable = true,
       .meaning = "k_gamma in gamma(V) = k_gamma e² (eq. 39)", .range = Range::non_negative()},
      {.path = "control.pump_max_m3_s", .unit = "m³/s", .field = TANK_FIELD(control.pump_max_m3_s),
       .reloadable = true, .meaning = "q_max, the most the pump delivers (controller, safety layer, plant)",
       .range = Range::positive()},
      {.path = "control.mode_blend_s", .unit = "s", .field = TANK_FIELD(control.mode_blend_s), .reloadable = true,
       .meaning = "fade time of the output from one law to the other on a mode change (0 = at once)",
       .range = Range::closed(0.0, 60.0)},
      {.path = "control.socket", .unit = "", .field = TANK_FIELD(commands.socket),
       .meaning = "command socket (tankd --runtime-dir overrides it)"},
      {.path = "control.setpoint_min_m", .unit = "m", .field = TANK_FIELD(commands.setpoint_min_m),
       .reloadable = true, .meaning = "lowest setpoint the config and set_setpoint accept",
       .range = Range::closed(0.0, kCheckedLevelMax_m)},
      {.path = "control.setpoint_max_m", .unit = "m", .field = TANK_FIELD(commands.setpoint_max_m),
       .reloadable = true, .meaning = "highest setpoint the config and set_setpoint accept",
       .range = Range::closed(0.0, kCheckedLevelMax_m)},
      {.path = "control.allowed_uids", .unit = "", .field = TANK_FIELD(commands.allowed_uids),
       .meaning = "uids that may send commands"},
      {.path = "control.allowed_gids", .unit = "", .field = TANK_FIELD(commands.allowed_gids),
       .meaning = "groups that may send commands", .absent_means = "the daemon's own group"},
      {.path = "control.input_delay_s", .unit = "s", .field = TANK_FIELD(control.input_delay_s),
       .meaning = "tau_hat: the controller's belief about the pipe's dead time (the simulated plant's own is "
                  "sim.input_delay_s); the active_ftc predictor looks this far ahead, and its gains follow it",
       .range = Range::closed(0.0, control::TankController::kMaxInputDelay_s)},

      // control.active: the active FTC law's gains (absent: the rule from tau_hat) and its fault detector.
      {.path = "control.active.gain_k", .unit = "1/s", .field = TANK_FIELD(control.active.gain_k),
       .reloadable = true, .meaning = "K of the active law on the predicted level", .range = Range::positive(),
       .absent_means = "the rule: min(0.5, 0.8 / (1.25 tau_hat))"},
      {.path = "control.active.observer_bandwidth_rad_s", .unit = "rad/s",
       .field = TANK_FIELD(control.active.observer_bandwidth_rad_s), .reloadable = true,
       .meaning = "w_o, the extended-state observer's double pole", .range = Range::positive(),
       .absent_means = "the rule: min(4, 8 / tau_t, 32 / tau_t²), tau_t = 1.25 tau_hat"},
      {.path = "control.active.filter_s", .unit = "s", .field = TANK_FIELD(control.active.filter_s),
       .reloadable = true, .meaning = "T_f of the fault estimate's filter in the prediction (0 = none)",
       .range = Range::non_negative(), .absent_means = "the rule: 0 for tau_t <= 1 s, else 5 s"},
      {.path = "control.active.detect_threshold_m_s", .unit = "m/s",
       .field = TANK_FIELD(control.active.detect_threshold_m_s), .reloadable = true,
       .meaning = "the fault detector's threshold on its residual (the fault estimate against its fault-free "
                  "baseline)",
       .range = Range::positive(), .absent_means = "derived from control.active.sensor_noise_m"},
      {.path = "control.active.detect_hold_s", .unit = "s", .field = TANK_FIELD(control.active.detect_hold_s),
       .reloadable = true, .meaning = "how long the residual must stay above the threshold",
       .range = Range::non_negative(), .absent_means = "derived from control.active.sensor_noise_m"},
      {.path = "control.active.sensor_noise_m", .unit = "m", .field = TANK_FIELD(control.active.sensor_noise_m),
       .reloadable = true,
       .meaning = "standard deviation of the level sensor's noise that the detector's threshold and hold are "
                  "designed for", .range = Range::open_closed(0.0, 1.0)},

      // loop: tankd's real-time loop.
      {.path = "loop.period_ms", .unit = "ms", .field = TANK_FIELD(loop.period_ms),
       .meaning = "control loop period", .range = Range::closed(1.0, 1000.0)},
      {.path = "loop.rt_priority", .unit = "", .field = TANK_FIELD(loop.rt_priority),
       .meaning = "SCHED_FIFO priority of the RT thread", .int_min = 1, .int_max = 99},
      {.path = "loop.cpu", .unit = "", .field = TANK_FIELD(loop.cpu),
       .meaning = "CPU to pin the RT thread to (-1 = not pinned)", .int_min = -1, .int_max = 1023},
      {.path = "loop.lock_memory", .unit = "", .field = TANK_FIELD(loop.lock_memory),
       .meaning = "mlockall and a prefaulted stack"},
      {.path = "loop.test_hooks", .unit = "", .field = TANK_FIELD(loop.test_hooks),
       .meaning = "accept the test-only stall_loop command"},

      // safety: tankd's safety layer; a reload applies all of it.
      {.path = "safety.level_high_high_m", .unit = "m", .field = TANK_FIELD(safety.level_high_high_m),
       .reloadable = true, .meaning = "at or above this level: flow 0 (overflow protection)",
       .range = Range::open_closed(0.0, kCheckedLevelMax_m)},
      {.path = "safety.sensor_timeout_ms", .unit = "ms", .field = TANK_FIELD(safety.sensor_timeout_ms),
       .reloadable = true, .meaning = "a sample older than this is a sensor fault (flow 0)",
       .range = Range::closed(1.0, 60000.0)},
      {.path = "safety.recovery_samples", .unit = "", .field = TANK_FIELD(safety.recovery_samples),
       .reloadable = true, .meaning = "good samples in a row before leaving a sensor-fault state", .int_min = 1,
       .int_max = 100000},

      // driver: tankd's I/O driver, and the rig's CAN frames and socket.
      {.path = "driver.type", .unit = "", .field = TANK_FIELD(driver.type),
       .meaning = "I/O driver: sim (the simulated plant) or socketcan (the rig)", .choices = kDriverTypes},
      {.path = "driver.socketcan.interface", .unit = "", .field = TANK_FIELD(driver.socketcan.interface),
       .meaning = "CAN interface (also tank-plant's default)", .min_length = 1, .max_length = 15,
       .length_what = "an interface name"},
      {.path = "driver.socketcan.level_sensor_id", .unit = "", .field = TANK_FIELD(driver.socketcan.level_sensor_id),
       .meaning = "CAN ID of LevelSensor (sensor → tankd)", .int_min = 0, .int_max = kMaxCanId, .hex = true},
      {.path = "driver.socketcan.pump_command_id", .unit = "", .field = TANK_FIELD(driver.socketcan.pump_command_id),
       .meaning = "CAN ID of PumpCommand (tankd → pump)", .int_min = 0, .int_max = kMaxCanId, .hex = true},
      {.path = "driver.socketcan.pump_status_id", .unit = "", .field = TANK_FIELD(driver.socketcan.pump_status_id),
       .meaning = "CAN ID of PumpStatus (pump → tankd, optional)", .int_min = 0, .int_max = kMaxCanId, .hex = true},
      {.path = "driver.socketcan.rcvbuf_bytes", .unit = "bytes", .field = TANK_FIELD(driver.socketcan.rcvbuf_bytes),
       .meaning = "socket receive buffer", .int_min = kMinBufferBytes, .int_max = kMaxBufferBytes},
      {.path = "driver.socketcan.sndbuf_bytes", .unit = "bytes", .field = TANK_FIELD(driver.socketcan.sndbuf_bytes),
       .meaning = "socket send buffer", .int_min = kMinBufferBytes, .int_max = kMaxBufferBytes},
      {.path = "driver.socketcan.reattach_interval_ms", .unit = "ms",
       .field = TANK_FIELD(driver.socketcan.reattach_interval_ms),
       .meaning = "how often a lost interface is tried again (and a real controller's state read)",
       .range = Range::closed(10.0, 60000.0)},
      {.path = "driver.socketcan.bitrate_bps", .unit = "bit/s", .field = TANK_FIELD(driver.socketcan.bitrate_bps),
       .meaning = "the bus's bit rate, as set on the interface (tankd does not set it): the receive bound is "
                  "derived from it",
       .int_min = 10000, .int_max = 1000000},
      {.path = "driver.socketcan.max_rx_per_cycle", .unit = "frames",
       .field = TANK_FIELD(driver.socketcan.max_rx_per_cycle),
       .meaning = "frames one cycle takes from the socket at most; the rest wait for the next cycle. 0: derived, "
                  "2 x the 8-byte frames the bus carries in one loop.period_ms (91 at 500 kbit/s and 10 ms)",
       .int_min = 0, .int_max = kMaxRxPerCycleLimit},
      {.path = "driver.socketcan.babble_rate_factor", .unit = "",
       .field = TANK_FIELD(driver.socketcan.babble_rate_factor),
       .meaning = "frames on the level sensor's ID at more than this many times plant.sensor_rate_hz (counted "
                  "over 10 sensor periods, at least 100 ms) are a babbling node: flow 0 while it lasts",
       .range = Range::closed(1.5, 1000.0)},
      {.path = "driver.socketcan.babble_bound_cycles", .unit = "cycles",
       .field = TANK_FIELD(driver.socketcan.babble_bound_cycles),
       .meaning = "this many cycles in a row that stop at max_rx_per_cycle are a babbling node too",
       .int_min = 1, .int_max = 1000},

      // telemetry: tankd's telemetry socket.
      {.path = "telemetry.socket", .unit = "", .field = TANK_FIELD(telemetry.socket),
       .meaning = "telemetry socket (tankd --runtime-dir overrides it)"},
      {.path = "telemetry.rate_hz", .unit = "Hz", .field = TANK_FIELD(telemetry.rate_hz),
       .meaning = "telemetry rate (every N-th cycle)", .range = Range::open_closed(0.0, 1000.0)},
      {.path = "telemetry.max_clients", .unit = "", .field = TANK_FIELD(telemetry.max_clients),
       .meaning = "telemetry clients at once", .int_min = 1, .int_max = 4096},
      {.path = "telemetry.client_buffer_bytes", .unit = "bytes", .field = TANK_FIELD(telemetry.client_buffer_bytes),
       .meaning = "per-client buffer; a client that lets it fill is dropped", .int_min = kMinBufferBytes,
       .int_max = kMaxBufferBytes},

      // plant: tank-plant, the CAN node that plays the rig.
      {.path = "plant.sensor_rate_hz", .unit = "Hz", .field = TANK_FIELD(plant.sensor_rate_hz),
       .meaning = "the LevelSensor's rate: tank-plant sends at it, tankd's babbling detector expects it",
       .range = Range::closed(1.0, 1000.0)},
      {.path = "plant.pump_timeout_ms", .unit = "ms", .field = TANK_FIELD(plant.pump_timeout_ms),
       .meaning = "tank-plant stops the pump when no valid PumpCommand came for this long",
       .range = Range::closed(10.0, 60000.0)},

      // sim: the simulated plant (tank-sim, tankd's sim driver, tank-plant).
      {.path = "sim.x0_m", .unit = "m", .field = TANK_FIELD(sim.x0_m),
       .meaning = "initial level, also the plant's x on [-d, 0]", .range = Range::closed(0.0, kCheckedLevelMax_m)},
      {.path = "sim.input_delay_s", .unit = "s", .field = TANK_FIELD(sim.input_delay_s),
       .meaning = "pipe dead time tau between pump command and inflow", .range = Range::closed(0.0, 60.0)},
      {.path = "sim.sensor_noise_m", .unit = "m", .field = TANK_FIELD(sim.sensor_noise_m),
       .meaning = "standard deviation of Gaussian noise on the measured level", .range = Range::closed(0.0, 1.0)},
      {.path = "sim.seed", .unit = "", .field = TANK_FIELD(sim.seed), .meaning = "noise generator seed"},
      {.path = "sim.step_s", .unit = "s", .field = TANK_FIELD(sim.step_s),
       .meaning = "plant integration step (explicit Euler; also tank-sim's controller sample period)",
       .range = Range::open_closed(0.0, 0.1)},
      {.path = "sim.scenario", .unit = "", .field = TANK_FIELD(sim.scenario),
       .meaning = "scenario file whose faults the sim driver plays, relative to the config file's folder",
       .absent_means = "none"},

      // sim.plant_model: the simulated plant's own model keys (the controller keeps model.*).
      {.path = "sim.plant_model.tank_area_m2", .unit = "m²", .field = TANK_FIELD(sim.plant_model.tank_area_m2),
       .meaning = "the plant's tank cross-section S", .range = Range::positive(),
       .absent_means = "model.tank_area_m2"},
      {.path = "sim.plant_model.outlet_area_m2", .unit = "m²", .field = TANK_FIELD(sim.plant_model.outlet_area_m2),
       .meaning = "the plant's main outlet S_o1", .range = Range::non_negative(),
       .absent_means = "model.outlet_area_m2"},
      {.path = "sim.plant_model.inlet_gain_coeffs", .unit = "",
       .field = TANK_FIELD(sim.plant_model.inlet_gain_coeffs), .meaning = "the plant's [c0, c1, c2] of A(xd)",
       .absent_means = "model.inlet_gain_coeffs"},
      {.path = "sim.plant_model.gravity_m_s2", .unit = "m/s²", .field = TANK_FIELD(sim.plant_model.gravity_m_s2),
       .meaning = "the plant's g0", .range = Range::positive(), .absent_means = "model.gravity_m_s2"},
      {.path = "sim.plant_model.delay_s", .unit = "s", .field = TANK_FIELD(sim.plant_model.delay_s),
       .meaning = "the plant's state delay d", .range = Range::closed(0.0, 60.0), .absent_means = "model.delay_s"},
      // monitor: tank-monitor, the read-only metrics and dashboard daemon.
      {.path = "monitor.listen", .unit = "", .field = TANK_FIELD(monitor.listen),
       .meaning = "HTTP address: a numeric IPv4 HOST:PORT or [IPv6]:PORT (tank-monitor --listen overrides it)",
       .min_length = 3, .max_length = 64, .length_what = "an address"},
      {.path = "monitor.events_hz", .unit = "Hz", .field = TANK_FIELD(monitor.events_hz),
       .meaning = "rate of the dashboard's events (GET /events), decimated from telemetry",
       .range = Range::closed(0.1, 50.0)},
      {.path = "monitor.max_clients", .unit = "", .field = TANK_FIELD(monitor.max_clients),
       .meaning = "GET /events clients at once; one more gets 503", .int_min = 1, .int_max = 256},
      {.path = "monitor.window_s", .unit = "s", .field = TANK_FIELD(monitor.window_s),
       .meaning = "the dashboard's moving window, replayed to a client when it connects",
       .range = Range::closed(10.0, 3600.0)},
      {.path = "monitor.max_connections", .unit = "", .field = TANK_FIELD(monitor.max_connections),
       .meaning = "HTTP connections at once, idle ones included; more are closed at accept", .int_min = 8,
       .int_max = 16384},
      {.path = "monitor.idle_timeout_s", .unit = "s", .field = TANK_FIELD(monitor.idle_timeout_s),
       .meaning = "an HTTP connection with nothing received or sent for this long is closed",
       .range = Range::closed(1.0, 600.0)},
  };
  return keys;
}

#undef TANK_FIELD
// clang-format on

constexpr SectionSpec kSections[] = {
    {"model",
     "the plant model of the paper's section IV-B (eqs. 21, 29, 32-33), for the controller and, unless "
     "sim.plant_model says otherwise, for every simulated plant"},
    {"control", "the control law (eqs. 35-39) and the command socket"},
    {"control.active",
     "the active FTC law (control.mode active_ftc): its gains, tuned from control.input_delay_s unless given, and "
     "its fault detector"},
    {"loop", "tankd's real-time loop"},
    {"safety", "tankd's safety layer"},
    {"driver", "tankd's I/O driver"},
    {"driver.socketcan",
     "the rig's CAN frames (classic CAN, 11-bit IDs) and the SocketCAN socket; tank-plant uses "
     "the same IDs"},
    {"telemetry", "tankd's telemetry socket"},
    {"plant", "tank-plant, the CAN node that plays the rig on a HIL bench"},
    {"sim", "the simulated plant: tank-sim, tankd's sim driver and tank-plant"},
    {"sim.plant_model",
     "the simulated plant's own model keys, where it differs from the controller's model.* (robustness to model "
     "error); each absent key is the model's"},
    {"monitor", "tank-monitor, the read-only Prometheus metrics and dashboard daemon (it reads telemetry.socket)"},
};

std::string num(double v) { return describe(Json(v)); }

// --- Rules ------------------------------------------------------------------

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
  };
  return rules;
}
// clang-format on

// --- Scenario keys ----------------------------------------------------------

// clang-format off
constexpr ScenarioKey kScenarioKeys[] = {
    {.key = "name", .role = ScenarioKeyRole::name, .type = "string", .unit = "", .absent = "the file's stem",
     .meaning = "the scenario's name in results"},
    {.key = "description", .role = ScenarioKeyRole::description, .type = "any value", .unit = "", .absent = "",
     .meaning = "text for people reading the file (not read)"},
    {.key = "$schema", .role = ScenarioKeyRole::schema, .type = "any value", .unit = "", .absent = "",
     .meaning = "editors' hint (not read)"},
    {.key = "duration_s", .role = ScenarioKeyRole::duration, .type = "number", .unit = "s", .required = true,
     .range = Range::open_closed(0.0, 1.0e6),
     .meaning = "run length of tank-sim and (without --duration) tank-plant; tankd's sim driver ignores it"},
    {.key = "overrides", .role = ScenarioKeyRole::overrides, .type = "object (a partial config)", .unit = "",
     .absent = "none",
     .meaning = "keys applied on top of the config and validated like it (tank-sim and tank-plant; tankd's sim "
                "driver rejects a scenario that has them)"},
    {.key = "faults", .role = ScenarioKeyRole::faults, .type = "array of fault objects", .unit = "",
     .absent = "none", .max_items = kMaxFaults, .meaning = "plant and sensor faults (below)"},
    {.key = "bus_faults", .role = ScenarioKeyRole::bus_faults, .type = "array of bus fault objects", .unit = "",
     .absent = "none", .max_items = kMaxFaults,
     .meaning = "faults tank-plant injects on the CAN bus (below); tank-sim and the sim driver ignore them"},
};
// clang-format on

}  // namespace

KeyType KeySpec::type() const noexcept {
  switch (field.index()) {
    case 0: return KeyType::number;
    case 1:
    case 2: return KeyType::integer;
    case 3: return KeyType::unsigned64;
    case 4: return KeyType::boolean;
    case 5: return KeyType::string;
    case 6:
    case 7: return KeyType::choice;
    case 8: return KeyType::id_list;
    case 9: return KeyType::optional_id_list;
    case 10: return KeyType::coeffs3;
    case 11: return KeyType::optional_number;
    default: return KeyType::optional_coeffs3;
  }
}
static_assert(std::variant_size_v<FieldRef> == 13, "KeySpec::type() maps every FieldRef alternative");

std::string_view KeySpec::section() const noexcept { return path.substr(0, path.rfind('.')); }
std::string_view KeySpec::name() const noexcept { return path.substr(path.rfind('.') + 1); }

std::string_view SectionSpec::name() const noexcept {
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? path : path.substr(dot + 1);
}
std::string_view SectionSpec::parent() const noexcept {
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? std::string_view{} : path.substr(0, dot);
}


std::span<const KeySpec> config_keys() { return key_table(); }
std::span<const SectionSpec> config_sections() { return kSections; }
std::span<const ConfigRule> config_rules() { return rule_table(); }
std::span<const ScenarioKey> scenario_keys() { return kScenarioKeys; }

const ScenarioKey& scenario_key(ScenarioKeyRole role) {
  for (const auto& k : kScenarioKeys) {
    if (k.role == role) return k;
  }
  return kScenarioKeys[0];  // unreachable: every role has a row (tested)
}

const KeySpec* find_key(std::string_view path) {
  for (const auto& k : key_table()) {
    if (k.path == path) return &k;
  }
  return nullptr;
}

nlohmann::json key_value(const KeySpec& key, const Config& c) {
  // The accessors take a Config& so that the reader can write through them;
  // here they only read.
  Config& m = const_cast<Config&>(c);
  return std::visit(
      [&key, &m](auto get) -> nlohmann::json {
        const auto& v = get(m);
        using V = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<V, control::ControlMode> || std::is_same_v<V, DriverType>) {
          return std::string(key.choices[static_cast<std::size_t>(v)]);
        } else if constexpr (std::is_same_v<V, std::optional<std::vector<std::uint32_t>>> ||
                             std::is_same_v<V, std::optional<double>> ||
                             std::is_same_v<V, std::optional<std::array<double, 3>>>) {
          return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
        } else {
          return nlohmann::json(v);
        }
      },
      key.field);
}

nlohmann::json default_value(const KeySpec& key) {
  static const Config defaults{};
  return key_value(key, defaults);
}

std::vector<KeyChange> changed_keys(const Config& before, const Config& after) {
  std::vector<KeyChange> changes;
  for (const auto& key : key_table()) {
    const nlohmann::json a = key_value(key, before);
    const nlohmann::json b = key_value(key, after);
    if (a != b) changes.push_back({std::string(key.path), a.dump(), b.dump(), key.reloadable});
  }
  return changes;
}

}  // namespace tank::config
