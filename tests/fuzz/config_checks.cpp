#include "config_checks.hpp"

#include <algorithm>
#include <cmath>

#include "fuzz_targets.hpp"

namespace tank::fuzz {

using nlohmann::json;

namespace {

std::string num(double v) { return json(v).dump(); }

void check_finite(double v, const char* name) { FUZZ_CHECK(std::isfinite(v), std::string(name) + " = " + num(v)); }

void check_range(double v, double lo, double hi, bool lo_open, bool hi_open, const char* name) {
  check_finite(v, name);
  const bool ok = (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  FUZZ_CHECK(ok, std::string(name) + " = " + num(v) + " outside [" + num(lo) + ", " + num(hi) + "]");
}

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLevelMax_m = 2.0;

// The minimum of 1 + c0 + c1 x + c2 x^2 on [0, kLevelMax_m], exactly (not on a grid).
double min_one_plus_a(const std::array<double, 3>& k, double& at_m) {
  auto f = [&k](double x) { return 1.0 + k[0] + x * (k[1] + x * k[2]); };
  at_m = 0.0;
  double lowest = f(0.0);
  if (f(kLevelMax_m) < lowest) {
    lowest = f(kLevelMax_m);
    at_m = kLevelMax_m;
  }
  if (k[2] > 0.0) {
    const double vertex = -k[1] / (2.0 * k[2]);
    if (vertex > 0.0 && vertex < kLevelMax_m && f(vertex) < lowest) {
      lowest = f(vertex);
      at_m = vertex;
    }
  }
  return lowest;
}

bool head_matches(const std::string& problem, const std::string& head) {
  if (head.empty() || !problem.starts_with(head)) return false;
  if (problem.size() == head.size()) return true;
  const char next = problem[head.size()];
  return next == '.' || next == '[' || next == ':' || next == ' ';
}

}  // namespace

const std::vector<std::string>& config_sections() {
  static const std::vector<std::string> s{"model",     "control", "sim",    "loop",   "safety",
                                          "telemetry", "plant",   "driver", "monitor"};
  return s;
}

json config_to_json(const config::Config& c) {
  json j;
  const auto& m = c.model;
  j["model"] = {{"tank_area_m2", m.tank.tank_area_m2},
                {"outlet_area_m2", m.tank.outlet_area_m2},
                {"inlet_gain_coeffs", m.tank.inlet_gain_coeffs},
                {"gravity_m_s2", m.tank.gravity_m_s2},
                {"delay_s", m.delay_s}};
  const auto& k = c.control;
  j["control"] = {{"mode", control::to_string(k.mode)},
                  {"setpoint_m", k.setpoint_m},
                  {"gain_k", k.gain_k},
                  {"gamma_gain", k.gamma_gain},
                  {"pump_max_m3_s", k.pump_max_m3_s},
                  {"mode_blend_s", k.mode_blend_s},
                  {"socket", c.commands.socket},
                  {"setpoint_min_m", c.commands.setpoint_min_m},
                  {"setpoint_max_m", c.commands.setpoint_max_m},
                  {"allowed_uids", c.commands.allowed_uids},
                  {"input_delay_s", k.input_delay_s}};
  if (c.commands.allowed_gids) j["control"]["allowed_gids"] = *c.commands.allowed_gids;
  json active = {{"sensor_noise_m", k.active.sensor_noise_m}};
  if (k.active.gain_k) active["gain_k"] = *k.active.gain_k;
  if (k.active.observer_bandwidth_rad_s) active["observer_bandwidth_rad_s"] = *k.active.observer_bandwidth_rad_s;
  if (k.active.filter_s) active["filter_s"] = *k.active.filter_s;
  if (k.active.detect_threshold_m_s) active["detect_threshold_m_s"] = *k.active.detect_threshold_m_s;
  if (k.active.detect_hold_s) active["detect_hold_s"] = *k.active.detect_hold_s;
  j["control"]["active"] = std::move(active);
  j["sim"] = {{"x0_m", c.sim.x0_m},
              {"input_delay_s", c.sim.input_delay_s},
              {"sensor_noise_m", c.sim.sensor_noise_m},
              {"flow_noise_m3_s", c.sim.flow_noise_m3_s},
              {"seed", c.sim.seed},
              {"step_s", c.sim.step_s},
              {"scenario", c.sim.scenario}};
  const auto& pm = c.sim.plant_model;
  json plant_model = json::object();
  if (pm.tank_area_m2) plant_model["tank_area_m2"] = *pm.tank_area_m2;
  if (pm.outlet_area_m2) plant_model["outlet_area_m2"] = *pm.outlet_area_m2;
  if (pm.inlet_gain_coeffs) plant_model["inlet_gain_coeffs"] = *pm.inlet_gain_coeffs;
  if (pm.gravity_m_s2) plant_model["gravity_m_s2"] = *pm.gravity_m_s2;
  if (pm.delay_s) plant_model["delay_s"] = *pm.delay_s;
  j["sim"]["plant_model"] = std::move(plant_model);
  j["loop"] = {{"period_ms", c.loop.period_ms},
               {"rt_priority", c.loop.rt_priority},
               {"cpu", c.loop.cpu},
               {"lock_memory", c.loop.lock_memory},
               {"test_hooks", c.loop.test_hooks}};
  j["safety"] = {{"level_high_high_m", c.safety.level_high_high_m},
                 {"sensor_timeout_ms", c.safety.sensor_timeout_ms},
                 {"recovery_samples", c.safety.recovery_samples}};
  const auto& s = c.driver.socketcan;
  j["driver"] = {{"type", c.driver.type == config::DriverType::socketcan ? "socketcan" : "sim"},
                 {"socketcan",
                  {{"interface", s.interface},
                   {"level_sensor_id", s.level_sensor_id},
                   {"pump_command_id", s.pump_command_id},
                   {"pump_status_id", s.pump_status_id},
                   {"rcvbuf_bytes", s.rcvbuf_bytes},
                   {"sndbuf_bytes", s.sndbuf_bytes},
                   {"reattach_interval_ms", s.reattach_interval_ms},
                   {"bitrate_bps", s.bitrate_bps},
                   {"max_rx_per_cycle", s.max_rx_per_cycle},
                   {"babble_rate_factor", s.babble_rate_factor},
                   {"babble_bound_cycles", s.babble_bound_cycles},
                   {"pump_status", control::to_string(s.pump_status)}}}};
  j["telemetry"] = {{"socket", c.telemetry.socket},
                    {"rate_hz", c.telemetry.rate_hz},
                    {"max_clients", c.telemetry.max_clients},
                    {"client_buffer_bytes", c.telemetry.client_buffer_bytes}};
  j["plant"] = {{"sensor_rate_hz", c.plant.sensor_rate_hz},
                {"pump_timeout_ms", c.plant.pump_timeout_ms},
                {"pump_reports_flow", c.plant.pump_reports_flow}};
  const auto& d = c.diagnosis;
  j["diagnosis"] = {{"sensor_resolution_m", d.sensor_resolution_m},
                    {"on_pump_fault", control::to_string(d.on_pump_fault)},
                    {"on_leak", control::to_string(d.on_leak)},
                    {"twin_margin_m", d.twin_margin_m}};
  if (c.diagnosis_noise.sensor_noise_m) j["diagnosis"]["sensor_noise_m"] = *c.diagnosis_noise.sensor_noise_m;
  if (c.diagnosis_noise.flow_noise_m3_s) j["diagnosis"]["flow_noise_m3_s"] = *c.diagnosis_noise.flow_noise_m3_s;
  j["monitor"] = {{"listen", c.monitor.listen},
                  {"events_hz", c.monitor.events_hz},
                  {"max_clients", c.monitor.max_clients},
                  {"window_s", c.monitor.window_s},
                  {"max_connections", c.monitor.max_connections},
                  {"idle_timeout_s", c.monitor.idle_timeout_s}};
  return j;
}

json fault_to_json(const config::FaultSpec& f) {
  json j;
  j["type"] = config::to_string(f.type);
  j["start_s"] = f.start_s;
  if (std::isfinite(f.end_s)) j["end_s"] = f.end_s;
  switch (f.type) {
    case config::FaultType::loss_of_effectiveness: j["alpha"] = f.alpha; break;
    case config::FaultType::leak: j["area_m2"] = f.area_m2; break;
    case config::FaultType::additive:
      j["amplitude_m3_s"] = f.amplitude_m3_s;
      // 0 is "absent" (a constant F); written, it would be rejected (> 0).
      if (f.period_s != 0.0) j["period_s"] = f.period_s;
      break;
    case config::FaultType::sensor_silence:
    case config::FaultType::sensor_invalid:
    case config::FaultType::sensor_nan:
    case config::FaultType::sensor_stuck:
    case config::FaultType::pump_dead:
    case config::FaultType::pump_alarm: break;
    case config::FaultType::sensor_bias: j["offset_m"] = f.offset_m; break;
    case config::FaultType::sensor_drift: j["rate_m_s"] = f.rate_m_s; break;
    case config::FaultType::sensor_spike:
      j["amplitude_m"] = f.amplitude_m;
      j["period_s"] = f.period_s;
      break;
    case config::FaultType::pump_stuck: j["flow_m3_s"] = f.flow_m3_s; break;
    case config::FaultType::flow_sensor_bias: j["offset_m3_s"] = f.offset_m3_s; break;
    case config::FaultType::sensor_noise: j["noise_m"] = f.noise_m; break;
  }
  return j;
}

void check_accepted_config(const config::Config& c) {
  const auto& t = c.model.tank;
  check_range(t.tank_area_m2, 0, kInf, true, false, "model.tank_area_m2");
  check_range(t.outlet_area_m2, 0, kInf, false, false, "model.outlet_area_m2");
  for (double k : t.inlet_gain_coeffs) check_finite(k, "model.inlet_gain_coeffs[i]");
  check_range(t.gravity_m_s2, 0, kInf, true, false, "model.gravity_m_s2");
  check_range(c.model.delay_s, 0, 60, false, false, "model.delay_s");
  double at_m = 0.0;
  const double lowest = min_one_plus_a(t.inlet_gain_coeffs, at_m);
  FUZZ_CHECK(lowest > 0.0, "accepted inlet_gain_coeffs give 1 + A(x) = " + num(lowest) + " at x = " + num(at_m) +
                               " m: " + json(t.inlet_gain_coeffs).dump());

  const auto& k = c.control;
  check_range(k.setpoint_m, 0, kLevelMax_m, false, false, "control.setpoint_m");
  check_range(k.gain_k, 0, kInf, true, false, "control.gain_k");
  check_range(k.gamma_gain, 0, kInf, false, false, "control.gamma_gain");
  check_range(k.pump_max_m3_s, 0, kInf, true, false, "control.pump_max_m3_s");
  check_range(k.mode_blend_s, 0, 60, false, false, "control.mode_blend_s");
  check_range(c.commands.setpoint_min_m, 0, kLevelMax_m, false, false, "control.setpoint_min_m");
  check_range(c.commands.setpoint_max_m, 0, kLevelMax_m, false, false, "control.setpoint_max_m");
  FUZZ_CHECK(c.commands.setpoint_min_m < c.commands.setpoint_max_m, "setpoint_min_m >= setpoint_max_m");
  FUZZ_CHECK(k.setpoint_m >= c.commands.setpoint_min_m && k.setpoint_m <= c.commands.setpoint_max_m,
             "setpoint_m outside [setpoint_min_m, setpoint_max_m]");
  check_range(k.input_delay_s, 0, 600, false, false, "control.input_delay_s");
  FUZZ_CHECK(k.input_delay_s / std::min(c.sim.step_s, c.loop.period_ms * 1e-3) <= 1.0e7,
             "controller input-delay history longer than 1e7 steps");
  const auto& a = k.active;
  if (a.gain_k) check_range(*a.gain_k, 0, kInf, true, false, "control.active.gain_k");
  if (a.observer_bandwidth_rad_s) {
    check_range(*a.observer_bandwidth_rad_s, 0, kInf, true, false, "control.active.observer_bandwidth_rad_s");
  }
  if (a.filter_s) check_range(*a.filter_s, 0, kInf, false, false, "control.active.filter_s");
  if (a.detect_threshold_m_s)
    check_range(*a.detect_threshold_m_s, 0, kInf, true, false, "control.active.detect_threshold_m_s");
  if (a.detect_hold_s) check_range(*a.detect_hold_s, 0, kInf, false, false, "control.active.detect_hold_s");
  check_range(a.sensor_noise_m, 0, 1, true, false, "control.active.sensor_noise_m");

  check_range(c.sim.x0_m, 0, kLevelMax_m, false, false, "sim.x0_m");
  check_range(c.sim.input_delay_s, 0, 60, false, false, "sim.input_delay_s");
  check_range(c.sim.sensor_noise_m, 0, 1, false, false, "sim.sensor_noise_m");
  check_range(c.sim.flow_noise_m3_s, 0, 1, false, false, "sim.flow_noise_m3_s");
  const auto& d = c.diagnosis;
  check_range(d.sensor_noise_m, 0, 1, false, false, "diagnosis.sensor_noise_m");
  check_range(d.flow_noise_m3_s, 0, 1, false, false, "diagnosis.flow_noise_m3_s");
  check_range(d.sensor_resolution_m, 0, 0.1, true, false, "diagnosis.sensor_resolution_m");
  FUZZ_CHECK(d.twin_margin_m >= 0.0 && d.twin_margin_m < c.safety.level_high_high_m, "diagnosis.twin_margin_m");
  FUZZ_CHECK(d.sensor_noise_m == c.diagnosis_noise.sensor_noise_m.value_or(c.sim.sensor_noise_m),
             "diagnosis.sensor_noise_m not the key or sim.sensor_noise_m");
  check_range(c.sim.step_s, 0, 0.1, true, false, "sim.step_s");
  FUZZ_CHECK(c.model.delay_s / c.sim.step_s <= 1.0e7, "delay history longer than 1e7 steps");
  FUZZ_CHECK(c.sim.input_delay_s / c.sim.step_s <= 1.0e7, "input delay history longer than 1e7 steps");
  const auto& pm = c.sim.plant_model;
  if (pm.tank_area_m2) check_range(*pm.tank_area_m2, 0, kInf, true, false, "sim.plant_model.tank_area_m2");
  if (pm.outlet_area_m2) check_range(*pm.outlet_area_m2, 0, kInf, false, false, "sim.plant_model.outlet_area_m2");
  if (pm.gravity_m_s2) check_range(*pm.gravity_m_s2, 0, kInf, true, false, "sim.plant_model.gravity_m_s2");
  if (pm.delay_s) {
    check_range(*pm.delay_s, 0, 60, false, false, "sim.plant_model.delay_s");
    FUZZ_CHECK(*pm.delay_s / c.sim.step_s <= 1.0e7, "plant delay history longer than 1e7 steps");
  }
  if (pm.inlet_gain_coeffs) {
    double plant_at_m = 0.0;
    const double plant_lowest = min_one_plus_a(*pm.inlet_gain_coeffs, plant_at_m);
    FUZZ_CHECK(plant_lowest > 0.0, "accepted sim.plant_model.inlet_gain_coeffs give 1 + A(x) = " + num(plant_lowest));
  }

  check_range(c.loop.period_ms, 1, 1000, false, false, "loop.period_ms");
  FUZZ_CHECK(c.loop.rt_priority >= 1 && c.loop.rt_priority <= 99,
             "loop.rt_priority = " + std::to_string(c.loop.rt_priority));
  FUZZ_CHECK(c.loop.cpu >= -1 && c.loop.cpu <= 1023, "loop.cpu = " + std::to_string(c.loop.cpu));

  check_range(c.safety.level_high_high_m, 0, kLevelMax_m, true, false, "safety.level_high_high_m");
  FUZZ_CHECK(c.safety.level_high_high_m > c.commands.setpoint_max_m, "level_high_high_m <= setpoint_max_m");
  check_range(c.safety.sensor_timeout_ms, 1, 60000, false, false, "safety.sensor_timeout_ms");
  FUZZ_CHECK(c.safety.sensor_timeout_ms >= c.loop.period_ms, "sensor_timeout_ms < period_ms");
  FUZZ_CHECK(c.safety.recovery_samples >= 1 && c.safety.recovery_samples <= 100000, "safety.recovery_samples");

  const auto& s = c.driver.socketcan;
  FUZZ_CHECK(!s.interface.empty() && s.interface.size() <= 15, "driver.socketcan.interface = " + s.interface);
  FUZZ_CHECK(s.level_sensor_id <= 0x7FF && s.pump_command_id <= 0x7FF && s.pump_status_id <= 0x7FF,
             "a CAN id beyond 11 bits");
  FUZZ_CHECK(s.level_sensor_id != s.pump_command_id && s.level_sensor_id != s.pump_status_id &&
                 s.pump_command_id != s.pump_status_id,
             "CAN ids not distinct");
  FUZZ_CHECK(s.rcvbuf_bytes >= 4096 && s.rcvbuf_bytes <= 64U * 1024 * 1024, "rcvbuf_bytes");
  FUZZ_CHECK(s.sndbuf_bytes >= 4096 && s.sndbuf_bytes <= 64U * 1024 * 1024, "sndbuf_bytes");
  check_range(s.reattach_interval_ms, 10, 60000, false, false, "driver.socketcan.reattach_interval_ms");
  FUZZ_CHECK(s.bitrate_bps >= 10000 && s.bitrate_bps <= 1000000, "driver.socketcan.bitrate_bps");
  // Written out here, not taken from tank/config/can_bus.hpp: the oracle stays independent of the code it checks.
  // A bus carries at most one 8-byte frame per 111 bit times (no stuff bits, with the intermission).
  const double bus_frames_per_cycle = c.loop.period_ms * 1e-3 * s.bitrate_bps / 111.0;
  FUZZ_CHECK(s.max_rx_per_cycle <= 65535, "driver.socketcan.max_rx_per_cycle above 65535");
  FUZZ_CHECK(s.max_rx_per_cycle == 0 || s.max_rx_per_cycle + 1e-6 >= bus_frames_per_cycle,
             "max_rx_per_cycle below the bus's frames per cycle");
  check_range(s.babble_rate_factor, 1.5, 1000, false, false, "driver.socketcan.babble_rate_factor");
  FUZZ_CHECK(s.babble_rate_factor * c.plant.sensor_rate_hz < s.bitrate_bps / 111.0,
             "babbling threshold above what the bus carries");
  FUZZ_CHECK(s.babble_bound_cycles >= 1 && s.babble_bound_cycles <= 1000, "driver.socketcan.babble_bound_cycles");

  check_range(c.telemetry.rate_hz, 0, 1000, true, false, "telemetry.rate_hz");
  FUZZ_CHECK(c.telemetry.rate_hz <= 1000.0 / c.loop.period_ms + 1e-9, "telemetry faster than the loop");
  FUZZ_CHECK(c.telemetry.max_clients >= 1 && c.telemetry.max_clients <= 4096, "telemetry.max_clients");
  FUZZ_CHECK(c.telemetry.client_buffer_bytes >= 4096 && c.telemetry.client_buffer_bytes <= 64U * 1024 * 1024,
             "telemetry.client_buffer_bytes");
  check_range(c.plant.sensor_rate_hz, 1, 1000, false, false, "plant.sensor_rate_hz");
  check_range(c.plant.pump_timeout_ms, 10, 1000, false, false, "plant.pump_timeout_ms");
  // monitor.listen: bound as written, so only a numeric address with a port.
  {
    const std::string& l = c.monitor.listen;
    const auto colon = l.rfind(':');
    FUZZ_CHECK(colon != std::string::npos && colon + 1 < l.size() && l.size() <= 64, "monitor.listen = " + l);
    const std::string port = colon == std::string::npos ? "" : l.substr(colon + 1);
    FUZZ_CHECK(!port.empty() && port.size() <= 5 && port.find_first_not_of("0123456789") == std::string::npos &&
                   std::stoul(port) <= 65535,
               "monitor.listen port = " + port);
    FUZZ_CHECK(l.find_first_not_of("0123456789abcdefABCDEF.:[]") == std::string::npos,
               "monitor.listen not numeric: " + l);
  }
  check_range(c.monitor.events_hz, 0.1, 50, false, false, "monitor.events_hz");
  FUZZ_CHECK(c.monitor.max_clients >= 1 && c.monitor.max_clients <= 256, "monitor.max_clients");
  check_range(c.monitor.window_s, 10, 3600, false, false, "monitor.window_s");
  FUZZ_CHECK(c.monitor.max_connections >= 8 && c.monitor.max_connections <= 16384, "monitor.max_connections");
  check_range(c.monitor.idle_timeout_s, 1, 600, false, false, "monitor.idle_timeout_s");
  for (auto id : c.commands.allowed_uids) FUZZ_CHECK(id != 0xFFFFFFFFU, "uid -1 accepted");
  if (c.commands.allowed_gids) {
    for (auto id : *c.commands.allowed_gids) FUZZ_CHECK(id != 0xFFFFFFFFU, "gid -1 accepted");
  }
}

void check_accepted_fault(const config::FaultSpec& f, const std::string& where) {
  FUZZ_CHECK(static_cast<std::size_t>(f.type) < config::kFaultTypeCount, where + ": type out of range");
  FUZZ_CHECK(std::isfinite(f.start_s) && f.start_s >= 0.0, where + ".start_s = " + num(f.start_s));
  FUZZ_CHECK(!std::isnan(f.end_s) && f.end_s > f.start_s, where + ".end_s = " + num(f.end_s));
  FUZZ_CHECK(f.alpha > 0.0 && f.alpha <= 1.0, where + ".alpha = " + num(f.alpha));
  FUZZ_CHECK(std::isfinite(f.area_m2) && f.area_m2 >= 0.0, where + ".area_m2 = " + num(f.area_m2));
  if (f.type == config::FaultType::leak) FUZZ_CHECK(f.area_m2 > 0.0, where + ": leak without area");
  FUZZ_CHECK(f.amplitude_m3_s >= -1.0 && f.amplitude_m3_s <= 1.0, where + ".amplitude_m3_s");
  FUZZ_CHECK(std::isfinite(f.period_s) && f.period_s >= 0.0, where + ".period_s = " + num(f.period_s));
  if (f.type == config::FaultType::sensor_spike) FUZZ_CHECK(f.period_s > 0.0, where + ": spike without period");
  FUZZ_CHECK(f.offset_m >= -2.0 && f.offset_m <= 2.0, where + ".offset_m = " + num(f.offset_m));
  FUZZ_CHECK(f.rate_m_s >= -1.0 && f.rate_m_s <= 1.0, where + ".rate_m_s = " + num(f.rate_m_s));
  FUZZ_CHECK(f.amplitude_m >= -2.0 && f.amplitude_m <= 2.0, where + ".amplitude_m = " + num(f.amplitude_m));
  FUZZ_CHECK(f.flow_m3_s >= 0.0 && f.flow_m3_s <= 1.0, where + ".flow_m3_s = " + num(f.flow_m3_s));
  FUZZ_CHECK(f.offset_m3_s >= -1.0 && f.offset_m3_s <= 1.0, where + ".offset_m3_s = " + num(f.offset_m3_s));
}

void check_accepted_experiment(const config::ExperimentRun& run) {
  const config::Experiment& e = run.experiment;
  const double duration_s = run.scenario.duration_s;
  FUZZ_CHECK(e.setpoint_count <= config::kMaxSetpointSteps, "setpoint_count = " + std::to_string(e.setpoint_count));
  FUZZ_CHECK(e.mode_count <= config::kMaxModeSwitches, "mode_count = " + std::to_string(e.mode_count));
  const auto steps = e.setpoints();
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const std::string where = "setpoint[" + std::to_string(i) + "]";
    const config::SetpointStep& s = steps[i];
    FUZZ_CHECK(std::isfinite(s.at_s) && s.at_s >= 0.0 && s.at_s < duration_s, where + ".at_s = " + num(s.at_s));
    if (i > 0) FUZZ_CHECK(s.at_s > steps[i - 1].at_s, where + ".at_s not after the previous entry's");
    FUZZ_CHECK(s.m >= run.config.commands.setpoint_min_m && s.m <= run.config.commands.setpoint_max_m,
               where + ".m = " + num(s.m));
    FUZZ_CHECK(std::isfinite(s.ramp_s) && s.ramp_s >= 0.0, where + ".ramp_s = " + num(s.ramp_s));
    const double end_s = i + 1 < steps.size() ? steps[i + 1].at_s : duration_s;
    FUZZ_CHECK(s.ramp_s <= end_s - s.at_s, where + ".ramp_s = " + num(s.ramp_s) + " outlasts the entry");
  }
  const auto switches = e.mode_switches();
  for (std::size_t i = 0; i < switches.size(); ++i) {
    const std::string where = "mode[" + std::to_string(i) + "]";
    const config::ModeSwitch& m = switches[i];
    FUZZ_CHECK(std::isfinite(m.at_s) && m.at_s >= 0.0 && m.at_s < duration_s, where + ".at_s = " + num(m.at_s));
    if (i > 0) FUZZ_CHECK(m.at_s > switches[i - 1].at_s, where + ".at_s not after the previous entry's");
    FUZZ_CHECK(static_cast<std::size_t>(m.law) < control::kControlModeCount, where + ".law out of range");
  }
}

void check_rejection(const config::ConfigError& e, const std::vector<std::string>& heads) {
  FUZZ_CHECK(!e.problems().empty(), "ConfigError without problems");
  for (const auto& p : e.problems()) {
    FUZZ_CHECK(!p.empty(), "empty problem");
    FUZZ_CHECK(p.find('\n') == std::string::npos, "problem of several lines: " + json(p).dump());
    const bool named =
        std::any_of(heads.begin(), heads.end(), [&p](const std::string& h) { return head_matches(p, h); });
    FUZZ_CHECK(named, "problem names no key path: " + json(p).dump());
  }
}

std::vector<std::string> root_keys(std::string_view text) {
  std::vector<std::string> keys;
  const json doc = json::parse(text.begin(), text.end(), nullptr, false);
  if (!doc.is_object()) return keys;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    keys.push_back(it.key());
    keys.push_back(json(it.key()).dump());
  }
  return keys;
}

}  // namespace tank::fuzz
