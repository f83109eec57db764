#include "tank/config/config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "tank/config/json_reader.hpp"

namespace tank::config {

namespace {

std::string join_problems(const std::vector<std::string>& problems) {
  std::string s;
  for (const auto& p : problems) {
    if (!s.empty()) s += "\n";
    s += p;
  }
  return s;
}

// Levels over which g(xd) = (1 + A(xd))/S must stay positive for the nominal
// law (eq. 37) to be defined: the tank's whole plausible range.
constexpr double kCheckedLevelMax_m = 2.0;

void read_model(ObjectReader& r, ModelConfig& m) {
  r.number("tank_area_m2", m.tank.tank_area_m2, Range::positive());
  r.number("outlet_area_m2", m.tank.outlet_area_m2, Range::non_negative());
  if (const Json* c = r.raw("inlet_gain_coeffs")) {
    const std::string path = r.key_path("inlet_gain_coeffs");
    if (!c->is_array() || c->size() != 3) {
      const std::string got =
          c->is_array() ? "an array of " + std::to_string(c->size()) + (c->size() == 1 ? " element" : " elements")
                        : describe(*c);
      r.problems().add(path + " must be an array of 3 numbers [c0, c1, c2], got " + got);
    } else {
      bool ok = true;
      for (std::size_t i = 0; i < 3; ++i) {
        const Json& e = (*c)[i];
        if (!e.is_number() || !std::isfinite(e.get<double>())) {
          r.problems().add(path + "[" + std::to_string(i) + "] must be a finite number, got " + describe(e));
          ok = false;
        }
      }
      if (ok) {
        for (std::size_t i = 0; i < 3; ++i) m.tank.inlet_gain_coeffs[i] = (*c)[i].get<double>();
      }
    }
  }
  r.number("gravity_m_s2", m.tank.gravity_m_s2, Range::positive());
  r.number("delay_s", m.delay_s, Range::closed(0.0, 60.0));
  r.finish();
}

void read_control(ObjectReader& r, control::ControllerParams& c) {
  std::size_t mode = c.mode == control::ControlMode::ftc ? 1 : 0;
  if (r.choice("mode", {"nominal", "ftc"}, mode)) {
    c.mode = mode == 1 ? control::ControlMode::ftc : control::ControlMode::nominal;
  }
  r.number("setpoint_m", c.setpoint_m, Range::closed(0.0, kCheckedLevelMax_m));
  r.number("gain_k", c.gain_k, Range::positive());
  r.number("gamma_gain", c.gamma_gain, Range::non_negative());
  r.number("pump_max_m3_s", c.pump_max_m3_s, Range::positive());
  r.number("mode_blend_s", c.mode_blend_s, Range::closed(0.0, 60.0));
}

// The control.* keys that configure the command socket (same JSON object as
// the law's parameters).
void read_commands(ObjectReader& r, CommandConfig& c) {
  r.string("socket", c.socket);
  r.number("setpoint_min_m", c.setpoint_min_m, Range::closed(0.0, kCheckedLevelMax_m));
  r.number("setpoint_max_m", c.setpoint_max_m, Range::closed(0.0, kCheckedLevelMax_m));
  auto id_list = [&r](std::string_view key, std::vector<std::uint32_t>& out) {
    const Json* v = r.raw(key);
    if (v == nullptr) return false;
    if (!v->is_array()) {
      r.problems().add(r.key_path(key) + " must be an array of numeric ids, got " + describe(*v));
      return false;
    }
    std::vector<std::uint32_t> ids;
    bool ok = true;
    for (std::size_t i = 0; i < v->size(); ++i) {
      const Json& e = (*v)[i];
      if (!e.is_number_unsigned() || e.get<std::uint64_t>() > 0xFFFFFFFEULL) {
        r.problems().add(r.key_path(key) + "[" + std::to_string(i) + "] must be an id in [0, 4294967294], got " +
                         describe(e));
        ok = false;
      } else {
        ids.push_back(static_cast<std::uint32_t>(e.get<std::uint64_t>()));
      }
    }
    if (ok) out = std::move(ids);
    return ok;
  };
  id_list("allowed_uids", c.allowed_uids);
  std::vector<std::uint32_t> gids;
  if (id_list("allowed_gids", gids)) c.allowed_gids = std::move(gids);
}

void read_loop(ObjectReader& r, LoopConfig& l) {
  r.number("period_ms", l.period_ms, Range::closed(1.0, 1000.0));
  long long v = 0;
  if (r.integer("rt_priority", v, 1, 99)) l.rt_priority = static_cast<int>(v);
  if (r.integer("cpu", v, -1, 1023)) l.cpu = static_cast<int>(v);
  r.boolean("lock_memory", l.lock_memory);
  r.boolean("test_hooks", l.test_hooks);
  r.finish();
}

void read_safety(ObjectReader& r, SafetyConfig& s) {
  r.number("level_high_high_m", s.level_high_high_m, Range::open_closed(0.0, kCheckedLevelMax_m));
  r.number("sensor_timeout_ms", s.sensor_timeout_ms, Range::closed(1.0, 60000.0));
  long long v = 0;
  if (r.integer("recovery_samples", v, 1, 100000)) s.recovery_samples = static_cast<std::uint32_t>(v);
  r.finish();
}

void read_can_id(ObjectReader& r, std::string_view key, std::uint32_t& out) {
  long long v = 0;
  if (r.integer(key, v, 0, 0x7FF)) out = static_cast<std::uint32_t>(v);  // 11-bit standard IDs only
}

void read_socketcan(ObjectReader& r, SocketCanConfig& s) {
  if (r.string("interface", s.interface) && (s.interface.empty() || s.interface.size() > 15)) {
    r.problems().add(r.key_path("interface") + " must be an interface name of 1..15 characters, got " +
                     describe(Json(s.interface)));
  }
  read_can_id(r, "level_sensor_id", s.level_sensor_id);
  read_can_id(r, "pump_command_id", s.pump_command_id);
  read_can_id(r, "pump_status_id", s.pump_status_id);
  long long v = 0;
  if (r.integer("rcvbuf_bytes", v, 4096, 64LL * 1024 * 1024)) s.rcvbuf_bytes = static_cast<std::uint32_t>(v);
  if (r.integer("sndbuf_bytes", v, 4096, 64LL * 1024 * 1024)) s.sndbuf_bytes = static_cast<std::uint32_t>(v);
  r.number("reattach_interval_ms", s.reattach_interval_ms, Range::closed(10.0, 60000.0));
  r.finish();
  if (s.level_sensor_id == s.pump_command_id || s.level_sensor_id == s.pump_status_id ||
      s.pump_command_id == s.pump_status_id) {
    r.problems().add(r.path() + ": level_sensor_id, pump_command_id and pump_status_id must differ");
  }
}

void read_driver(ObjectReader& r, DriverConfig& d) {
  std::size_t type = d.type == DriverType::socketcan ? 1 : 0;
  if (r.choice("type", {"sim", "socketcan"}, type)) d.type = type == 1 ? DriverType::socketcan : DriverType::sim;
  ObjectReader s(r.raw("socketcan"), r.key_path("socketcan"), r.problems());
  read_socketcan(s, d.socketcan);
  r.finish();
}

void read_plant(ObjectReader& r, PlantNodeConfig& p) {
  r.number("sensor_rate_hz", p.sensor_rate_hz, Range::closed(1.0, 1000.0));
  r.number("pump_timeout_ms", p.pump_timeout_ms, Range::closed(10.0, 60000.0));
  r.finish();
}

void read_telemetry(ObjectReader& r, TelemetryConfig& t) {
  r.string("socket", t.socket);
  r.number("rate_hz", t.rate_hz, Range::open_closed(0.0, 1000.0));
  long long v = 0;
  if (r.integer("max_clients", v, 1, 4096)) t.max_clients = static_cast<std::uint32_t>(v);
  if (r.integer("client_buffer_bytes", v, 4096, 64LL * 1024 * 1024)) t.client_buffer_bytes = static_cast<std::uint32_t>(v);
  r.finish();
}

void read_sim(ObjectReader& r, SimConfig& s) {
  r.number("x0_m", s.x0_m, Range::closed(0.0, kCheckedLevelMax_m));
  r.number("input_delay_s", s.input_delay_s, Range::closed(0.0, 60.0));
  r.number("sensor_noise_m", s.sensor_noise_m, Range::closed(0.0, 1.0));
  r.unsigned_integer("seed", s.seed);
  r.number("step_s", s.step_s, Range::open_closed(0.0, 0.1));
  r.string("scenario", s.scenario);
  r.finish();
}

// Checks that span sections.
void check_consistency(const Config& c, Problems& problems) {
  const auto& k = c.model.tank.inlet_gain_coeffs;
  auto one_plus_a = [&k](double x) { return 1.0 + k[0] + x * (k[1] + x * k[2]); };
  auto report = [&problems](double value, double x) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "model.inlet_gain_coeffs give 1 + A(x) = %g <= 0 at x = %g m; g(xd) must stay > 0 on [0, %g] m",
                  value, x, kCheckedLevelMax_m);
    problems.add(buf);
  };
  bool positive = true;
  for (int i = 0; i <= 200 && positive; ++i) {
    const double x = kCheckedLevelMax_m * i / 200.0;
    if (!(one_plus_a(x) > 0.0)) {
      report(one_plus_a(x), x);
      positive = false;
    }
  }
  // The grid reports the first level (in 1 cm steps) where g(xd) fails; a
  // narrow dip between grid points is the parabola's minimum, checked exactly.
  if (positive && k[2] > 0.0) {
    const double vertex = -k[1] / (2.0 * k[2]);
    if (vertex > 0.0 && vertex < kCheckedLevelMax_m && !(one_plus_a(vertex) > 0.0)) report(one_plus_a(vertex), vertex);
  }
  if (c.model.delay_s > 0.0 && c.model.delay_s / c.sim.step_s > 1.0e7) {
    problems.add("model.delay_s / sim.step_s must be <= 1e7 (history length), got " +
                 describe(Json(c.model.delay_s / c.sim.step_s)));
  }
  if (!(c.commands.setpoint_min_m < c.commands.setpoint_max_m)) {
    problems.add("control.setpoint_min_m must be < control.setpoint_max_m (" + describe(Json(c.commands.setpoint_max_m)) +
                 "), got " + describe(Json(c.commands.setpoint_min_m)));
  } else if (c.control.setpoint_m < c.commands.setpoint_min_m || c.control.setpoint_m > c.commands.setpoint_max_m) {
    problems.add("control.setpoint_m must be in [control.setpoint_min_m, control.setpoint_max_m] = [" +
                 describe(Json(c.commands.setpoint_min_m)) + ", " + describe(Json(c.commands.setpoint_max_m)) +
                 "], got " + describe(Json(c.control.setpoint_m)));
  }
  if (!(c.safety.level_high_high_m > c.commands.setpoint_max_m)) {
    problems.add("safety.level_high_high_m must be > control.setpoint_max_m (" +
                 describe(Json(c.commands.setpoint_max_m)) + "), got " + describe(Json(c.safety.level_high_high_m)));
  }
  if (c.telemetry.rate_hz > 1000.0 / c.loop.period_ms + 1e-9) {
    problems.add("telemetry.rate_hz must be <= the loop rate 1000/loop.period_ms (" +
                 describe(Json(1000.0 / c.loop.period_ms)) + " Hz), got " + describe(Json(c.telemetry.rate_hz)));
  }
  if (c.safety.sensor_timeout_ms < c.loop.period_ms) {
    problems.add("safety.sensor_timeout_ms must be >= loop.period_ms (" + describe(Json(c.loop.period_ms)) +
                 "), got " + describe(Json(c.safety.sensor_timeout_ms)));
  }
  if (c.sim.input_delay_s > 0.0 && c.sim.input_delay_s / c.sim.step_s > 1.0e7) {
    problems.add("sim.input_delay_s / sim.step_s must be <= 1e7 (history length), got " +
                 describe(Json(c.sim.input_delay_s / c.sim.step_s)));
  }
}

// The root of a config or scenario document; `origin` (its file name) tells
// the two apart when both are parsed together.
bool require_object(const Json& doc, std::string_view origin, Problems& problems) {
  if (doc.is_object()) return true;
  problems.add(std::string(origin) + ": the document must be an object, got " + describe(doc));
  return false;
}

// Reads every section of a config document (a full config, or a scenario's
// partial overrides) into `c`, with `prefix` before each key path.
void read_config(const Json& doc, const std::string& prefix, Config& c, Problems& problems) {
  ObjectReader root(&doc, prefix, problems);
  if (!root.valid()) return;
  {
    ObjectReader r(root.raw("model"), root.key_path("model"), problems);
    read_model(r, c.model);
  }
  {
    ObjectReader r(root.raw("control"), root.key_path("control"), problems);
    read_control(r, c.control);
    read_commands(r, c.commands);
    r.finish();
  }
  {
    ObjectReader r(root.raw("loop"), root.key_path("loop"), problems);
    read_loop(r, c.loop);
  }
  {
    ObjectReader r(root.raw("safety"), root.key_path("safety"), problems);
    read_safety(r, c.safety);
  }
  {
    ObjectReader r(root.raw("driver"), root.key_path("driver"), problems);
    read_driver(r, c.driver);
  }
  {
    ObjectReader r(root.raw("telemetry"), root.key_path("telemetry"), problems);
    read_telemetry(r, c.telemetry);
  }
  {
    ObjectReader r(root.raw("plant"), root.key_path("plant"), problems);
    read_plant(r, c.plant);
  }
  {
    ObjectReader r(root.raw("sim"), root.key_path("sim"), problems);
    read_sim(r, c.sim);
  }
  root.raw("$schema");  // editors' hint, allowed and ignored
  root.finish();
}

FaultSpec read_fault(const Json& j, const std::string& path, Problems& problems) {
  FaultSpec f;
  ObjectReader r(&j, path, problems);
  if (!r.valid()) return f;
  std::size_t type = 0;
  const bool have_type = r.choice(
      "type", {"loss_of_effectiveness", "leak", "additive", "sensor_silence", "sensor_invalid", "sensor_nan"}, type, true);
  f.type = static_cast<FaultType>(type);
  const bool start_ok = r.number("start_s", f.start_s, Range::non_negative());
  // Read even when absent, so that "end_s" is among the known keys listed
  // when some other key of the fault is a typo.
  const bool end_ok = r.number("end_s", f.end_s, Range::non_negative());
  // An invalid start_s is reported already; comparing with it would only add noise.
  if (end_ok && (start_ok || !r.has("start_s")) && !(f.end_s > f.start_s)) {
    const std::string start_text = start_ok ? describe(*r.raw("start_s")) : std::string("0 by default");
    problems.add(r.key_path("end_s") + " must be > start_s (" + start_text + "), got " + describe(*r.raw("end_s")));
  }
  if (have_type) {
    switch (f.type) {
      case FaultType::loss_of_effectiveness:
        r.required_number("alpha", f.alpha, Range::open_closed(0.0, 1.0));
        break;
      case FaultType::leak:
        r.required_number("area_m2", f.area_m2, Range::positive());
        break;
      case FaultType::additive:
        r.required_number("amplitude_m3_s", f.amplitude_m3_s, Range::closed(-1.0, 1.0));
        r.number("period_s", f.period_s, Range::positive());
        break;
      case FaultType::sensor_silence:
      case FaultType::sensor_invalid:
      case FaultType::sensor_nan:
        break;  // only the time window
    }
  } else {
    // Without a valid type nobody can say which parameters belong; the type
    // error is the one to report, not every parameter as an unknown key.
    for (const char* key : {"alpha", "area_m2", "amplitude_m3_s", "period_s"}) r.raw(key);
  }
  r.raw("name");  // a free-form label for people reading the file
  r.finish();
  return f;
}

BusFaultSpec read_bus_fault(const Json& j, const std::string& path, Problems& problems) {
  BusFaultSpec f;
  ObjectReader r(&j, path, problems);
  if (!r.valid()) return f;
  std::size_t type = 0;
  const bool have_type = r.choice("type",
                                  {"drop", "bad_crc", "repeat_counter", "skip_counter", "wrong_dlc", "foreign_id",
                                   "error_passive", "bus_off", "overfill"},
                                  type, true);
  f.type = static_cast<BusFaultType>(type);
  const bool start_ok = r.number("start_s", f.start_s, Range::non_negative());
  const bool end_ok = r.number("end_s", f.end_s, Range::non_negative());
  if (end_ok && (start_ok || !r.has("start_s")) && !(f.end_s > f.start_s)) {
    problems.add(r.key_path("end_s") + " must be > start_s, got " + describe(*r.raw("end_s")));
  }
  if (have_type && f.type == BusFaultType::overfill) {
    r.required_number("flow_m3_s", f.flow_m3_s, Range::open_closed(0.0, 1.0));
  } else {
    r.raw("flow_m3_s");
    if (have_type && r.has("flow_m3_s")) problems.add(r.key_path("flow_m3_s") + " is only for type overfill");
  }
  r.raw("name");
  r.finish();
  return f;
}

Scenario read_scenario(const Json& doc, Problems& problems, const Json*& overrides) {
  Scenario s;
  overrides = nullptr;
  ObjectReader r(&doc, "", problems);
  if (!r.valid()) return s;
  r.string("name", s.name);
  r.raw("description");
  r.raw("$schema");
  r.required_number("duration_s", s.duration_s, Range::open_closed(0.0, 1.0e6));
  if (const Json* o = r.raw("overrides")) {
    if (!o->is_object()) {
      problems.add("overrides must be an object (a partial config), got " + describe(*o));
    } else {
      overrides = o;
    }
  }
  if (const Json* faults = r.raw("faults")) {
    if (!faults->is_array()) {
      problems.add("faults must be an array of fault objects, got " + describe(*faults));
    } else if (faults->size() > kMaxFaults) {
      problems.add("faults must have at most " + std::to_string(kMaxFaults) + " entries, got " +
                   std::to_string(faults->size()));
    } else {
      for (std::size_t i = 0; i < faults->size(); ++i) {
        s.faults.push_back(read_fault((*faults)[i], "faults[" + std::to_string(i) + "]", problems));
      }
    }
  }
  if (const Json* bus = r.raw("bus_faults")) {
    if (!bus->is_array()) {
      problems.add("bus_faults must be an array of bus fault objects, got " + describe(*bus));
    } else if (bus->size() > kMaxFaults) {
      problems.add("bus_faults must have at most " + std::to_string(kMaxFaults) + " entries, got " +
                   std::to_string(bus->size()));
    } else {
      for (std::size_t i = 0; i < bus->size(); ++i) {
        s.bus_faults.push_back(read_bus_fault((*bus)[i], "bus_faults[" + std::to_string(i) + "]", problems));
      }
    }
  }
  r.finish();
  return s;
}

}  // namespace

const char* to_string(BusFaultType t) noexcept {
  switch (t) {
    case BusFaultType::drop: return "drop";
    case BusFaultType::bad_crc: return "bad_crc";
    case BusFaultType::repeat_counter: return "repeat_counter";
    case BusFaultType::skip_counter: return "skip_counter";
    case BusFaultType::wrong_dlc: return "wrong_dlc";
    case BusFaultType::foreign_id: return "foreign_id";
    case BusFaultType::error_passive: return "error_passive";
    case BusFaultType::bus_off: return "bus_off";
    case BusFaultType::overfill: return "overfill";
  }
  return "unknown";
}

const char* to_string(FaultType t) noexcept {
  switch (t) {
    case FaultType::loss_of_effectiveness: return "loss_of_effectiveness";
    case FaultType::leak: return "leak";
    case FaultType::additive: return "additive";
    case FaultType::sensor_silence: return "sensor_silence";
    case FaultType::sensor_invalid: return "sensor_invalid";
    case FaultType::sensor_nan: return "sensor_nan";
  }
  return "unknown";
}

ConfigError::ConfigError(std::vector<std::string> problems)
    : std::runtime_error(join_problems(problems)), problems_(std::move(problems)) {}

Config parse_config(std::string_view json_text, std::string_view origin) {
  Problems problems;
  Json doc;
  Config c;
  if (parse_json(json_text, origin, doc, problems) && require_object(doc, origin, problems)) {
    read_config(doc, "", c, problems);
    if (problems.empty()) check_consistency(c, problems);
  }
  if (!problems.empty()) throw ConfigError(problems.take());
  return c;
}

Run parse_run(std::string_view config_text, std::string_view config_origin, std::string_view scenario_text,
              std::string_view scenario_origin) {
  Problems problems;
  Json config_doc;
  Json scenario_doc;
  Run run;
  const bool config_ok = parse_json(config_text, config_origin, config_doc, problems);
  const bool scenario_ok = parse_json(scenario_text, scenario_origin, scenario_doc, problems);
  if (config_ok && scenario_ok) {
    const bool config_is_object = require_object(config_doc, config_origin, problems);
    const bool scenario_is_object = require_object(scenario_doc, scenario_origin, problems);
    if (config_is_object && scenario_is_object) {
      read_config(config_doc, "", run.config, problems);
      const Json* overrides = nullptr;
      run.scenario = read_scenario(scenario_doc, problems, overrides);
      if (overrides != nullptr) read_config(*overrides, "overrides", run.config, problems);
      if (problems.empty()) check_consistency(run.config, problems);
    }
  }
  if (!problems.empty()) throw ConfigError(problems.take());
  return run;
}

FaultSpec parse_fault(std::string_view json_text, std::string_view path) {
  Problems problems;
  Json doc;
  FaultSpec f;
  if (parse_json(json_text, path, doc, problems)) f = read_fault(doc, std::string(path), problems);
  if (!problems.empty()) throw ConfigError(problems.take());
  return f;
}

std::string read_text_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError({path.string() + ": cannot open: " + std::strerror(errno)});
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError({path.string() + ": read error"});
  return ss.str();
}

Config load_config(const std::filesystem::path& config_path) {
  Config c = parse_config(read_text_file(config_path), config_path.string());
  c.origin_dir = config_path.parent_path();
  return c;
}

std::optional<Run> load_run_reporting(std::string_view program, const std::string& config_path,
                                      const std::string& scenario_path_or_empty) {
  try {
    return load_run(config_path, scenario_path_or_empty.empty()
                                     ? std::nullopt
                                     : std::optional<std::filesystem::path>(scenario_path_or_empty));
  } catch (const ConfigError& e) {
    for (const auto& p : e.problems()) std::fprintf(stderr, "%.*s: %s\n", static_cast<int>(program.size()), program.data(), p.c_str());
    return std::nullopt;
  }
}

std::filesystem::path resolve_path(const Config& c, const std::string& path) {
  const std::filesystem::path p(path);
  return p.is_absolute() || c.origin_dir.empty() ? p : c.origin_dir / p;
}

Run load_run(const std::filesystem::path& config_path, const std::optional<std::filesystem::path>& scenario_path) {
  const std::string config_text = read_text_file(config_path);
  if (!scenario_path) {
    Run run;
    run.config = parse_config(config_text, config_path.string());
    run.config.origin_dir = config_path.parent_path();
    run.scenario.name = "none";
    return run;
  }
  Run run = parse_run(config_text, config_path.string(), read_text_file(*scenario_path), scenario_path->string());
  run.config.origin_dir = config_path.parent_path();
  if (run.scenario.name.empty()) run.scenario.name = scenario_path->stem().string();
  return run;
}

}  // namespace tank::config
