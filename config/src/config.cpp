#include "tank/config/config.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <type_traits>
#include <variant>

#include "tank/config/fault_table.hpp"
#include "tank/config/json_reader.hpp"
#include "tank/config/keys.hpp"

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

// A list of uids or gids; nothing when absent or invalid.
std::optional<std::vector<std::uint32_t>> read_id_list(ObjectReader& r, std::string_view key) {
  const Json* v = r.raw(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_array()) {
    r.problems().add(r.key_path(key) + " must be an array of numeric ids, got " + describe(*v));
    return std::nullopt;
  }
  std::vector<std::uint32_t> ids;
  bool ok = true;
  for (std::size_t i = 0; i < v->size(); ++i) {
    const Json& e = (*v)[i];
    if (!e.is_number_unsigned() || e.get<std::uint64_t>() > kMaxId) {
      r.problems().add(r.key_path(key) + "[" + std::to_string(i) + "] must be an id in [0, " + std::to_string(kMaxId) +
                       "], got " + describe(e));
      ok = false;
    } else {
      ids.push_back(static_cast<std::uint32_t>(e.get<std::uint64_t>()));
    }
  }
  if (!ok) return std::nullopt;
  return ids;
}

// [c0, c1, c2]: set only when all three are finite numbers.
// True when the key was present and valid (`out` is set).
bool read_coeffs(ObjectReader& r, std::string_view key, std::array<double, 3>& out) {
  const Json* c = r.raw(key);
  if (c == nullptr) return false;
  const std::string path = r.key_path(key);
  if (!c->is_array() || c->size() != 3) {
    const std::string got =
        c->is_array() ? "an array of " + std::to_string(c->size()) + (c->size() == 1 ? " element" : " elements")
                      : describe(*c);
    r.problems().add(path + " must be an array of 3 numbers [c0, c1, c2], got " + got);
    return false;
  }
  bool ok = true;
  for (std::size_t i = 0; i < 3; ++i) {
    const Json& e = (*c)[i];
    if (!e.is_number() || !std::isfinite(e.get<double>())) {
      r.problems().add(path + "[" + std::to_string(i) + "] must be a finite number, got " + describe(e));
      ok = false;
    }
  }
  if (ok) {
    for (std::size_t i = 0; i < 3; ++i) out[i] = (*c)[i].get<double>();
  }
  return ok;
}

// Reads one key of the table into `c`: the same reads, in the same order,
// with the same problems, as when each section had a hand-written reader.
void read_key(ObjectReader& r, const KeySpec& key, Config& c) {
  const std::string_view name = key.name();
  std::visit(
      [&](auto get) {
        auto& field = get(c);
        using V = std::decay_t<decltype(field)>;
        if constexpr (std::is_same_v<V, double>) {
          r.number(name, field, key.range);
        } else if constexpr (std::is_same_v<V, int> || std::is_same_v<V, std::uint32_t>) {
          long long v = 0;
          if (r.integer(name, v, key.int_min, key.int_max)) field = static_cast<V>(v);
        } else if constexpr (std::is_same_v<V, std::uint64_t>) {
          r.unsigned_integer(name, field);
        } else if constexpr (std::is_same_v<V, bool>) {
          r.boolean(name, field);
        } else if constexpr (std::is_same_v<V, std::string>) {
          if (r.string(name, field) && key.max_length > 0 &&
              (field.size() < key.min_length || field.size() > key.max_length)) {
            r.problems().add(r.key_path(name) + " must be " + std::string(key.length_what) + " of " +
                             std::to_string(key.min_length) + ".." + std::to_string(key.max_length) +
                             " characters, got " + describe(Json(field)));
          }
        } else if constexpr (std::is_enum_v<V>) {
          std::size_t index = static_cast<std::size_t>(field);
          if (r.choice(name, key.choices, index)) field = static_cast<V>(index);
        } else if constexpr (std::is_same_v<V, std::vector<std::uint32_t>> ||
                             std::is_same_v<V, std::optional<std::vector<std::uint32_t>>>) {
          if (auto ids = read_id_list(r, name)) field = std::move(*ids);
        } else if constexpr (std::is_same_v<V, std::optional<double>>) {
          double v = 0.0;
          if (r.number(name, v, key.range)) field = v;
        } else if constexpr (std::is_same_v<V, std::optional<std::array<double, 3>>>) {
          std::array<double, 3> v{};
          if (read_coeffs(r, name, v)) field = v;
        } else {
          static_assert(std::is_same_v<V, std::array<double, 3>>, "a FieldRef type read_key does not handle");
          read_coeffs(r, name, field);
        }
      },
      key.field);
}

// A section of the document and, after its keys, the sections nested in it;
// then its unknown keys, then the rules that belong to it.
void read_section(ObjectReader& parent, const SectionSpec& section, Config& c, Problems& problems) {
  ObjectReader r(parent.raw(section.name()), parent.key_path(section.name()), problems);
  for (const KeySpec& key : config_keys()) {
    if (key.section() == section.path) read_key(r, key, c);
  }
  for (const SectionSpec& child : config_sections()) {
    if (child.parent() == section.path) read_section(r, child, c, problems);
  }
  r.finish();
  for (const ConfigRule& rule : config_rules()) {
    if (rule.section == section.path) rule.check(c, r.path(), problems);
  }
}

// The rules that span sections, once every key has been read without a problem.
void check_consistency(const Config& c, Problems& problems) {
  bool previous_held = true;
  for (const ConfigRule& rule : config_rules()) {
    if (!rule.section.empty()) continue;
    if (rule.only_if_previous_holds && !previous_held) continue;
    previous_held = rule.check(c, "", problems);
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
  for (const SectionSpec& section : config_sections()) {
    if (section.parent().empty()) read_section(root, section, c, problems);
  }
  root.raw("$schema");  // editors' hint, allowed and ignored
  root.finish();
}

// The `type` names of a fault table, in enum order (ObjectReader::choice's index).
template <typename Info>
std::vector<std::string_view> type_names(std::span<const Info> table) {
  std::vector<std::string_view> names;
  for (const Info& kind : table) names.push_back(kind.name);
  return names;
}

// The numeric parameters of one fault type, as its table row lists them.
template <typename Info, typename Spec>
void read_params(ObjectReader& r, const Info& kind, Spec& f) {
  for (const auto& p : kind.params) {
    if (p.required) {
      r.required_number(p.key, f.*p.field, p.range);
    } else {
      r.number(p.key, f.*p.field, p.range);
    }
  }
}

template <typename Info>
bool has_param(const Info& kind, std::string_view key) {
  for (const auto& p : kind.params) {
    if (p.key == key) return true;
  }
  return false;
}

FaultSpec read_fault(const Json& j, const std::string& path, Problems& problems) {
  static const std::vector<std::string_view> kNames = type_names(fault_types());
  FaultSpec f;
  ObjectReader r(&j, path, problems);
  if (!r.valid()) return f;
  std::size_t type = 0;
  const bool have_type = r.choice("type", kNames, type, true);
  f.type = static_cast<FaultType>(type);
  const bool start_ok = r.number("start_s", f.start_s, fault_object_key("start_s").range);
  // Read even when absent, so that "end_s" is among the known keys listed
  // when some other key of the fault is a typo.
  const bool end_ok = r.number("end_s", f.end_s, fault_object_key("end_s").range);
  // An invalid start_s is reported already; comparing with it would only add noise.
  if (end_ok && (start_ok || !r.has("start_s")) && !(f.end_s > f.start_s)) {
    const std::string start_text = start_ok ? describe(*r.raw("start_s")) : std::string("0 by default");
    problems.add(r.key_path("end_s") + " must be > start_s (" + start_text + "), got " + describe(*r.raw("end_s")));
  }
  if (have_type) {
    // A parameter of another type is then an unknown key.
    read_params(r, fault_info(f.type), f);
  } else {
    // Without a valid type nobody can say which parameters belong; the type
    // error is the one to report, not every parameter as an unknown key.
    for (const FaultInfo& kind : fault_types()) {
      for (const auto& p : kind.params) r.raw(p.key);
    }
  }
  r.raw("name");  // a free-form label for people reading the file
  r.finish();
  return f;
}

BusFaultSpec read_bus_fault(const Json& j, const std::string& path, Problems& problems) {
  static const std::vector<std::string_view> kNames = type_names(bus_fault_types());
  BusFaultSpec f;
  ObjectReader r(&j, path, problems);
  if (!r.valid()) return f;
  std::size_t type = 0;
  const bool have_type = r.choice("type", kNames, type, true);
  f.type = static_cast<BusFaultType>(type);
  const bool start_ok = r.number("start_s", f.start_s, fault_object_key("start_s").range);
  const bool end_ok = r.number("end_s", f.end_s, fault_object_key("end_s").range);
  if (end_ok && (start_ok || !r.has("start_s")) && !(f.end_s > f.start_s)) {
    problems.add(r.key_path("end_s") + " must be > start_s, got " + describe(*r.raw("end_s")));
  }
  if (have_type) read_params(r, bus_fault_info(f.type), f);
  // A parameter of another bus fault type is known, but misplaced: named as such.
  std::vector<std::string_view> seen;
  for (const BusFaultInfo& kind : bus_fault_types()) {
    for (const auto& p : kind.params) {
      if ((have_type && has_param(bus_fault_info(f.type), p.key)) ||
          std::find(seen.begin(), seen.end(), p.key) != seen.end()) {
        continue;
      }
      seen.push_back(p.key);
      r.raw(p.key);
      if (!have_type || !r.has(p.key)) continue;
      std::string owners;
      for (const BusFaultInfo& other : bus_fault_types()) {
        if (!has_param(other, p.key)) continue;
        if (!owners.empty()) owners += " or ";
        owners += other.name;
      }
      problems.add(r.key_path(p.key) + " is only for type " + owners);
    }
  }
  r.raw("name");
  r.finish();
  return f;
}

// What the file leaves to other keys: the diagnosis's declared noise is the
// simulated rig's when diagnosis.* does not say.
void resolve_derived(Config& c) {
  c.diagnosis.sensor_noise_m = c.diagnosis_noise.sensor_noise_m.value_or(c.sim.sensor_noise_m);
  c.diagnosis.flow_noise_m3_s = c.diagnosis_noise.flow_noise_m3_s.value_or(c.sim.flow_noise_m3_s);
}

// A scenario's `faults` or `bus_faults` list.
template <typename Spec, typename ReadOne>
void read_fault_list(const Json& list, const ScenarioKey& key, std::string_view what, std::vector<Spec>& out,
                     Problems& problems, ReadOne read_one) {
  const std::string name(key.key);
  if (!list.is_array()) {
    problems.add(name + " must be an array of " + std::string(what) + " objects, got " + describe(list));
  } else if (list.size() > key.max_items) {
    problems.add(name + " must have at most " + std::to_string(key.max_items) + " entries, got " +
                 std::to_string(list.size()));
  } else {
    for (std::size_t i = 0; i < list.size(); ++i) {
      out.push_back(read_one(list[i], name + "[" + std::to_string(i) + "]", problems));
    }
  }
}

// What read_scenario leaves to be read once the config is: the overrides,
// and an experiment's schedule (judged against the config with overrides).
struct ScenarioParts {
  const Json* overrides{nullptr};
  const Json* setpoint{nullptr};
  const Json* mode{nullptr};
  const Json* duration{nullptr};  // set when duration_s is valid
};

// `experiment`: the document is read as an experiment file, which may have
// the experiment_only keys; a scenario reader refuses them, since it plays
// no schedule and would drop it silently.
Scenario read_scenario(const Json& doc, bool experiment, Problems& problems, ScenarioParts& parts) {
  Scenario s;
  parts = ScenarioParts{};
  ObjectReader r(&doc, "", problems);
  if (!r.valid()) return s;
  for (const ScenarioKey& key : scenario_keys()) {
    switch (key.role) {
      case ScenarioKeyRole::name: r.string(key.key, s.name); break;
      case ScenarioKeyRole::description:
      case ScenarioKeyRole::schema: r.raw(key.key); break;  // for people and editors: allowed, not read
      case ScenarioKeyRole::duration:
        if (r.required_number(key.key, s.duration_s, key.range)) parts.duration = r.raw(key.key);
        break;
      case ScenarioKeyRole::overrides:
        if (const Json* o = r.raw(key.key)) {
          if (!o->is_object()) {
            problems.add(std::string(key.key) + " must be an object (a partial config), got " + describe(*o));
          } else {
            parts.overrides = o;
            s.has_overrides = !o->empty();
          }
        }
        break;
      case ScenarioKeyRole::faults:
        if (const Json* list = r.raw(key.key)) read_fault_list(*list, key, "fault", s.faults, problems, read_fault);
        break;
      case ScenarioKeyRole::bus_faults:
        if (const Json* list = r.raw(key.key)) {
          read_fault_list(*list, key, "bus fault", s.bus_faults, problems, read_bus_fault);
        }
        break;
      case ScenarioKeyRole::setpoint:
      case ScenarioKeyRole::mode:
        if (const Json* list = r.raw(key.key)) {
          if (!experiment) {
            problems.add(std::string(key.key) + " is only read from an experiment file: a scenario plays no " +
                         std::string(key.key) + " schedule");
          } else {
            (key.role == ScenarioKeyRole::setpoint ? parts.setpoint : parts.mode) = list;
          }
        }
        break;
    }
  }
  r.finish();
  return s;
}

// A computed number in a problem, in its shortest form that reads back (60,
// 0.1, 1e-05).
std::string plain(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc{} ? std::string(buf, end) : describe(Json(v));
}

// The config's setpoint limits, when the config the run uses is valid enough
// to judge a schedule's setpoints by them.
struct SetpointLimits {
  double min_m;
  double max_m;
};

// The list's own shape: an array of at most key.max_items entries.
bool schedule_list_ok(const Json& list, const ScenarioKey& key, Problems& problems) {
  const std::string name(key.key);
  if (!list.is_array()) {
    std::string fields;
    for (const EntryKey& f : key.entries) fields += (fields.empty() ? "" : ", ") + std::string(f.key);
    problems.add(name + " must be an array of {" + fields + "} objects, got " + describe(list));
    return false;
  }
  if (list.size() > key.max_items) {
    problems.add(name + " must have at most " + std::to_string(key.max_items) + " entries, got " +
                 std::to_string(list.size()));
    return false;
  }
  return true;
}

std::string entry_path(const ScenarioKey& key, std::size_t i) {
  return std::string(key.key) + "[" + std::to_string(i) + "]";
}

// An entry's at_s (valid on its own): after the previous entry's (when that
// one is valid; an invalid one is reported already) and before the end.
void check_entry_time(const ScenarioKey& key, const Json& list, std::size_t i, double at_s, const double* previous_at_s,
                      const ScenarioParts& parts, double duration_s, Problems& problems) {
  const std::string path = entry_path(key, i) + ".at_s";
  const std::string got = describe(list[i]["at_s"]);
  if (previous_at_s != nullptr && !(at_s > *previous_at_s)) {
    problems.add(path + " must be > " + entry_path(key, i - 1) + ".at_s (" + describe(list[i - 1]["at_s"]) + "), got " +
                 got);
  }
  if (parts.duration != nullptr && !(at_s < duration_s)) {
    problems.add(path + " must be < duration_s (" + describe(*parts.duration) + "), got " + got);
  }
}

void read_setpoints(const Json& list, const ScenarioParts& parts, const Scenario& s,
                    const std::optional<SetpointLimits>& limits, Experiment& e, Problems& problems) {
  const ScenarioKey& key = scenario_key(ScenarioKeyRole::setpoint);
  if (!schedule_list_ok(list, key, problems)) return;
  const EntryKey& at_key = entry_key(key.role, "at_s");
  const EntryKey& m_key = entry_key(key.role, "m");
  const EntryKey& ramp_key = entry_key(key.role, "ramp_s");
  const std::size_t n = list.size();
  std::vector<bool> at_ok(n, false);
  std::vector<bool> ramp_ok(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    SetpointStep& step = e.setpoint[i];
    ObjectReader r(&list[i], entry_path(key, i), problems);
    if (!r.valid()) continue;
    at_ok[i] = r.required_number(at_key.key, step.at_s, at_key.range);
    const bool m_ok = r.required_number(m_key.key, step.m, m_key.range);
    ramp_ok[i] = r.number(ramp_key.key, step.ramp_s, ramp_key.range) || !r.has(ramp_key.key);
    r.finish();
    if (at_ok[i]) {
      const bool previous_ok = i > 0 && at_ok[i - 1];
      check_entry_time(key, list, i, step.at_s, previous_ok ? &e.setpoint[i - 1].at_s : nullptr, parts, s.duration_s,
                       problems);
    }
    if (m_ok && limits && (step.m < limits->min_m || step.m > limits->max_m)) {
      problems.add(r.key_path(m_key.key) + " must be in [control.setpoint_min_m, control.setpoint_max_m] = [" +
                   plain(limits->min_m) + ", " + plain(limits->max_m) + "], got " + describe(list[i][m_key.key]));
    }
  }
  e.setpoint_count = n;
  // A ramp ends by the next entry's start (or the run's end), so that one
  // entry is in effect at a time; compared only with times valid and in order.
  for (std::size_t i = 0; i < n; ++i) {
    const SetpointStep& step = e.setpoint[i];
    if (!at_ok[i] || !ramp_ok[i] || step.ramp_s == 0.0) continue;
    const std::string path = entry_path(key, i);
    const std::string got = describe(list[i][ramp_key.key]);
    if (i + 1 < n) {
      const SetpointStep& next = e.setpoint[i + 1];
      if (at_ok[i + 1] && next.at_s > step.at_s && step.ramp_s > next.at_s - step.at_s) {
        problems.add(path + ".ramp_s must be <= " + entry_path(key, i + 1) + ".at_s - " + path +
                     ".at_s = " + plain(next.at_s - step.at_s) + ", got " + got);
      }
    } else if (parts.duration != nullptr && step.at_s < s.duration_s && step.ramp_s > s.duration_s - step.at_s) {
      problems.add(path + ".ramp_s must be <= duration_s - " + path + ".at_s = " + plain(s.duration_s - step.at_s) +
                   ", got " + got);
    }
  }
}

void read_mode_switches(const Json& list, const ScenarioParts& parts, const Scenario& s, Experiment& e,
                        Problems& problems) {
  const ScenarioKey& key = scenario_key(ScenarioKeyRole::mode);
  if (!schedule_list_ok(list, key, problems)) return;
  const EntryKey& at_key = entry_key(key.role, "at_s");
  const EntryKey& law_key = entry_key(key.role, "law");
  const std::size_t n = list.size();
  std::vector<bool> at_ok(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    ModeSwitch& sw = e.mode[i];
    ObjectReader r(&list[i], entry_path(key, i), problems);
    if (!r.valid()) continue;
    at_ok[i] = r.required_number(at_key.key, sw.at_s, at_key.range);
    std::size_t law = 0;
    if (r.choice(law_key.key, law_key.choices, law, law_key.required)) sw.law = static_cast<control::ControlMode>(law);
    r.finish();
    if (at_ok[i]) {
      const bool previous_ok = i > 0 && at_ok[i - 1];
      check_entry_time(key, list, i, sw.at_s, previous_ok ? &e.mode[i - 1].at_s : nullptr, parts, s.duration_s,
                       problems);
    }
  }
  e.mode_count = n;
}

// Config and scenario (or experiment, when `experiment` is given) together.
Run read_run(std::string_view config_text, std::string_view config_origin, std::string_view scenario_text,
             std::string_view scenario_origin, Experiment* experiment) {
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
      // Whether the run's config (overrides applied) read without a problem:
      // only then are its setpoint limits the ones to judge a schedule by.
      bool keys_ok = problems.empty();
      ScenarioParts parts;
      run.scenario = read_scenario(scenario_doc, experiment != nullptr, problems, parts);
      if (parts.overrides != nullptr) {
        const std::size_t before = problems.list().size();
        read_config(*parts.overrides, "overrides", run.config, problems);
        keys_ok = keys_ok && problems.list().size() == before;
      }
      resolve_derived(run.config);
      if (experiment != nullptr) {
        std::optional<SetpointLimits> limits;
        const CommandConfig& cmd = run.config.commands;
        if (keys_ok && cmd.setpoint_min_m < cmd.setpoint_max_m)
          limits = SetpointLimits{cmd.setpoint_min_m, cmd.setpoint_max_m};
        if (parts.setpoint != nullptr)
          read_setpoints(*parts.setpoint, parts, run.scenario, limits, *experiment, problems);
        if (parts.mode != nullptr) read_mode_switches(*parts.mode, parts, run.scenario, *experiment, problems);
      }
      if (problems.empty()) check_consistency(run.config, problems);
    }
  }
  if (!problems.empty()) throw ConfigError(problems.take());
  return run;
}

// An experiment judged against a configuration already read (a running
// daemon's): no config text, and no overrides to apply.
LiveExperiment read_live_experiment(const Config& running, std::string_view text, std::string_view origin) {
  Problems problems;
  Json doc;
  LiveExperiment live;
  if (parse_json(text, origin, doc, problems) && require_object(doc, origin, problems)) {
    ScenarioParts parts;
    live.scenario = read_scenario(doc, true, problems, parts);
    if (live.scenario.has_overrides) {
      problems.add(std::string(scenario_key(ScenarioKeyRole::overrides).key) +
                   " must be empty for tankd, which runs on its running configuration: run this experiment on "
                   "tank-sim (tank-sim --experiment)");
    }
    if (!live.scenario.bus_faults.empty()) {
      problems.add(std::string(scenario_key(ScenarioKeyRole::bus_faults).key) +
                   " must be empty for tankd: bus faults are played by tank-plant on the bus, not by tankd");
    }
    const CommandConfig& cmd = running.commands;
    const SetpointLimits limits{cmd.setpoint_min_m, cmd.setpoint_max_m};
    if (parts.setpoint != nullptr)
      read_setpoints(*parts.setpoint, parts, live.scenario, limits, live.experiment, problems);
    if (parts.mode != nullptr) read_mode_switches(*parts.mode, parts, live.scenario, live.experiment, problems);
  }
  if (!problems.empty()) throw ConfigError(problems.take());
  return live;
}

}  // namespace

std::vector<std::string> rule_problems(const Config& c) {
  Problems problems;
  for (const ConfigRule& rule : config_rules()) {
    if (!rule.section.empty()) rule.check(c, std::string(rule.section), problems);
  }
  check_consistency(c, problems);
  return problems.take();
}

ConfigError::ConfigError(std::vector<std::string> problems)
    : std::runtime_error(join_problems(problems)), problems_(std::move(problems)) {}

Config parse_config(std::string_view json_text, std::string_view origin) {
  Problems problems;
  Json doc;
  Config c;
  if (parse_json(json_text, origin, doc, problems) && require_object(doc, origin, problems)) {
    read_config(doc, "", c, problems);
    // Derived keys first: the diagnosis's rule judges the noise it will be given.
    resolve_derived(c);
    if (problems.empty()) check_consistency(c, problems);
  }
  if (!problems.empty()) throw ConfigError(problems.take());
  return c;
}

Run parse_run(std::string_view config_text, std::string_view config_origin, std::string_view scenario_text,
              std::string_view scenario_origin) {
  return read_run(config_text, config_origin, scenario_text, scenario_origin, nullptr);
}

ExperimentRun parse_experiment(std::string_view config_text, std::string_view config_origin,
                               std::string_view experiment_text, std::string_view experiment_origin) {
  ExperimentRun r;
  static_cast<Run&>(r) = read_run(config_text, config_origin, experiment_text, experiment_origin, &r.experiment);
  return r;
}

LiveExperiment parse_live_experiment(const Config& running, std::string_view experiment_text,
                                     std::string_view experiment_origin) {
  return read_live_experiment(running, experiment_text, experiment_origin);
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

namespace {
// A command-line tool's report of a ConfigError: every problem as "PROGRAM: problem" on stderr.
void print_problems(std::string_view program, const ConfigError& e) {
  for (const auto& p : e.problems())
    std::fprintf(stderr, "%.*s: %s\n", static_cast<int>(program.size()), program.data(), p.c_str());
}
}  // namespace

std::optional<Run> load_run_reporting(std::string_view program, const std::string& config_path,
                                      const std::string& scenario_path_or_empty) {
  try {
    return load_run(config_path, scenario_path_or_empty.empty()
                                     ? std::nullopt
                                     : std::optional<std::filesystem::path>(scenario_path_or_empty));
  } catch (const ConfigError& e) {
    print_problems(program, e);
    return std::nullopt;
  }
}

ModelConfig plant_model(const Config& c) {
  ModelConfig m = c.model;
  const PlantModelOverride& o = c.sim.plant_model;
  if (o.tank_area_m2) m.tank.tank_area_m2 = *o.tank_area_m2;
  if (o.outlet_area_m2) m.tank.outlet_area_m2 = *o.outlet_area_m2;
  if (o.inlet_gain_coeffs) m.tank.inlet_gain_coeffs = *o.inlet_gain_coeffs;
  if (o.gravity_m_s2) m.tank.gravity_m_s2 = *o.gravity_m_s2;
  if (o.delay_s) m.delay_s = *o.delay_s;
  return m;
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

ExperimentRun load_experiment(const std::filesystem::path& config_path, const std::filesystem::path& experiment_path) {
  std::string config_text = read_text_file(config_path);
  std::string experiment_text = read_text_file(experiment_path);
  ExperimentRun run = parse_experiment(config_text, config_path.string(), experiment_text, experiment_path.string());
  run.config.origin_dir = config_path.parent_path();
  if (run.scenario.name.empty()) run.scenario.name = experiment_path.stem().string();
  run.config_text = std::move(config_text);
  run.experiment_text = std::move(experiment_text);
  return run;
}

std::optional<ExperimentRun> load_experiment_reporting(std::string_view program, const std::string& config_path,
                                                       const std::string& experiment_path) {
  try {
    return load_experiment(config_path, experiment_path);
  } catch (const ConfigError& e) {
    print_problems(program, e);
    return std::nullopt;
  }
}

std::optional<ListenAddress> parse_listen_address(std::string_view text) {
  ListenAddress a;
  std::string_view port;
  if (text.starts_with('[')) {
    const auto close = text.find(']');
    if (close == std::string_view::npos || close + 1 >= text.size() || text[close + 1] != ':') return std::nullopt;
    a.host = std::string(text.substr(1, close - 1));
    a.ipv6 = true;
    port = text.substr(close + 2);
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string_view::npos) return std::nullopt;
    a.host = std::string(text.substr(0, colon));
    port = text.substr(colon + 1);
  }
  unsigned char buf[16];
  if (inet_pton(a.ipv6 ? AF_INET6 : AF_INET, a.host.c_str(), buf) != 1) return std::nullopt;
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || ec != std::errc{} || end != port.data() + port.size() || value > 65535U) return std::nullopt;
  a.port = static_cast<std::uint16_t>(value);
  return a;
}

}  // namespace tank::config
