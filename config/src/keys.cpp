// The key table of tankd.json (keys.hpp): a row per key, the sections, and
// a Config read and compared through the rows.
#include "tank/config/keys.hpp"

#include <array>
#include <string>
#include <type_traits>
#include <variant>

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

// "name (meaning), ..." of a name table's rows, for a choice key's meaning.
template <typename Table>
std::string choices_text(const Table& table) {
  std::string s;
  for (std::size_t i = 0; i < std::size(table); ++i) {
    if (i > 0) s += i + 1 == std::size(table) ? " or " : ", ";
    s += std::string(table[i].name) + " (" + std::string(table[i].meaning) + ")";
  }
  return s;
}

std::string_view pump_status_meaning() {
  static const std::string text =
      "whether the rig's pump sends PumpStatus: " + choices_text(control::kPumpStatusModes);
  return text;
}

std::string_view on_pump_fault_meaning() {
  static const std::string text = "what tankd does on an isolated pump fault: " + choices_text(control::kFaultReactions);
  return text;
}

std::string_view on_leak_meaning() {
  static const std::string text = "what tankd does on an isolated leak: " + choices_text(control::kFaultReactions);
  return text;
}

constexpr long long kMaxCanId = 0x7FF;  // 11-bit standard IDs only
constexpr long long kMinBufferBytes = 4096;
constexpr long long kMaxBufferBytes = 64LL * 1024 * 1024;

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
      {.path = "driver.socketcan.pump_status", .unit = "", .field = TANK_FIELD(driver.socketcan.pump_status),
       .meaning = pump_status_meaning(), .choices = control::kPumpStatusModeNames},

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
      {.path = "telemetry.max_clients_per_uid", .unit = "", .field = TANK_FIELD(telemetry.max_clients_per_uid),
       .meaning = "telemetry clients one user (uid) holds at once; root and monitor.user are exempt",
       .int_min = 1, .int_max = 4096},
      {.path = "telemetry.reserved_clients", .unit = "", .field = TANK_FIELD(telemetry.reserved_clients),
       .meaning = "of telemetry.max_clients, slots only root and monitor.user may take (other users share the rest)",
       .int_min = 0, .int_max = 4096},

      // plant: tank-plant, the CAN node that plays the rig.
      {.path = "plant.sensor_rate_hz", .unit = "Hz", .field = TANK_FIELD(plant.sensor_rate_hz),
       .meaning = "the LevelSensor's rate: tank-plant sends at it, tankd's babbling detector expects it",
       .range = Range::closed(1.0, 1000.0)},
      {.path = "plant.pump_timeout_ms", .unit = "ms", .field = TANK_FIELD(plant.pump_timeout_ms),
       .meaning = "tank-plant stops the pump when no valid PumpCommand came for this long (reported in PumpStatus; "
                  "at most 1000 ms, the bound docs/protocols.md sets every pump node)",
       .range = Range::closed(10.0, 1000.0)},
      {.path = "plant.pump_reports_flow", .unit = "", .field = TANK_FIELD(plant.pump_reports_flow),
       .meaning = "the simulated rigs' pump reports its delivered flow: tank-plant sends PumpStatus at "
                  "plant.sensor_rate_hz, tank-sim and the sim driver measure it (the sim driver's pump status "
                  "is then required, else absent)"},

      // sim: the simulated plant (tank-sim, tankd's sim driver, tank-plant).
      {.path = "sim.x0_m", .unit = "m", .field = TANK_FIELD(sim.x0_m),
       .meaning = "initial level, also the plant's x on [-d, 0]", .range = Range::closed(0.0, kCheckedLevelMax_m)},
      {.path = "sim.input_delay_s", .unit = "s", .field = TANK_FIELD(sim.input_delay_s),
       .meaning = "pipe dead time tau between pump command and inflow", .range = Range::closed(0.0, 60.0)},
      {.path = "sim.sensor_noise_m", .unit = "m", .field = TANK_FIELD(sim.sensor_noise_m),
       .meaning = "standard deviation of Gaussian noise on the measured level", .range = Range::closed(0.0, 1.0)},
      {.path = "sim.flow_noise_m3_s", .unit = "m³/s", .field = TANK_FIELD(sim.flow_noise_m3_s),
       .meaning = "standard deviation of Gaussian noise on the pump's reported flow (its own stream from sim.seed)",
       .range = Range::closed(0.0, 1.0)},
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
      {.path = "monitor.max_connections_per_ip", .unit = "", .field = TANK_FIELD(monitor.max_connections_per_ip),
       .meaning = "of monitor.max_connections, those from one client address (on loopback every local client "
                  "shares 127.0.0.1); more are closed at accept", .int_min = 1, .int_max = 16384},
      {.path = "monitor.header_timeout_s", .unit = "s", .field = TANK_FIELD(monitor.header_timeout_s),
       .meaning = "a request whose headers are not complete this long after the connection opened (or after the "
                  "previous response) is closed, however slowly they trickle in", .range = Range::closed(1.0, 600.0)},
      {.path = "monitor.user", .unit = "", .field = TANK_FIELD(monitor.user),
       .meaning = "the system user tank-monitor runs as; tankd resolves it at start and keeps telemetry slots "
                  "for it (telemetry.reserved_clients)", .min_length = 1, .max_length = 32, .length_what = "a user name"},

      // experiment: what tankd may do when it runs an experiment (tankctl experiment run).
      {.path = "experiment.allow_fault_emulation", .unit = "", .field = TANK_FIELD(experiment.allow_fault_emulation),
       .meaning = "on a driver that does not simulate the plant, tankd emulates an experiment's faults "
                  "(loss_of_effectiveness and additive on the pump command it sends, sensor_bias, sensor_drift and "
                  "sensor_noise on the level reading); false: an experiment with faults is refused there"},

      // diagnosis: what the rig declares about itself, and the reactions. Restart-only: the diagnosis is built
      // with the loop.
      {.path = "diagnosis.sensor_noise_m", .unit = "m", .field = TANK_FIELD(diagnosis_noise.sensor_noise_m),
       .meaning = "the level sensor's declared noise (standard deviation); 0: unknown, the flatline check is off",
       .range = Range::closed(0.0, 1.0), .absent_means = "sim.sensor_noise_m"},
      {.path = "diagnosis.sensor_resolution_m", .unit = "m", .field = TANK_FIELD(diagnosis.sensor_resolution_m),
       .meaning = "the level reading's quantum (the LevelSensor frame's micrometre)",
       .range = Range::open_closed(0.0, 0.1)},
      {.path = "diagnosis.flow_noise_m3_s", .unit = "m³/s", .field = TANK_FIELD(diagnosis_noise.flow_noise_m3_s),
       .meaning = "the declared noise (standard deviation) of the pump's reported flow",
       .range = Range::closed(0.0, 1.0), .absent_means = "sim.flow_noise_m3_s"},
      {.path = "diagnosis.on_pump_fault", .unit = "", .field = TANK_FIELD(diagnosis.on_pump_fault),
       .meaning = on_pump_fault_meaning(), .choices = control::kFaultReactionNames},
      {.path = "diagnosis.on_leak", .unit = "", .field = TANK_FIELD(diagnosis.on_leak),
       .meaning = on_leak_meaning(), .choices = control::kFaultReactionNames},
      {.path = "diagnosis.twin_margin_m", .unit = "m", .field = TANK_FIELD(diagnosis.twin_margin_m),
       .meaning = "accommodating a lost flow stops (flow 0) once the level the tank would have, were the loss a "
                  "sensor error, reaches safety.level_high_high_m minus this margin",
       .range = Range::non_negative()},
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
    {"experiment", "experiments tankd runs on the live rig (tankctl experiment run)"},
    {"diagnosis",
     "the fault diagnosis: the noise and resolution the rig declares, and what tankd does on an isolated pump "
     "fault or leak (restart-only)"},
};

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
    case 12: return KeyType::optional_coeffs3;
    default: return KeyType::choice;
  }
}
static_assert(std::variant_size_v<FieldRef> == 15, "KeySpec::type() maps every FieldRef alternative");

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
        if constexpr (std::is_enum_v<V>) {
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

nlohmann::ordered_json config_document(const Config& c) {
  nlohmann::ordered_json doc = nlohmann::ordered_json::object();
  for (const auto& key : key_table()) {
    const nlohmann::json v = key_value(key, c);
    if (v.is_null()) continue;  // an absent optional key: absent in the document too
    nlohmann::ordered_json* node = &doc;
    std::string_view rest = key.path;
    for (std::size_t dot = rest.find('.'); dot != std::string_view::npos; dot = rest.find('.')) {
      node = &(*node)[std::string(rest.substr(0, dot))];
      rest.remove_prefix(dot + 1);
    }
    (*node)[std::string(rest)] = nlohmann::ordered_json::parse(v.dump());
  }
  return doc;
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

Config with_reloadable(const Config& running, const Config& next) {
  Config out = running;
  Config from = next;
  for (const auto& key : key_table()) {
    if (!key.reloadable) continue;
    std::visit([&](auto field) { field(out) = field(from); }, key.field);
  }
  return out;
}

}  // namespace tank::config
