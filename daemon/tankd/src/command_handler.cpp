#include "tank/daemon/command_handler.hpp"

#include <cmath>
#include <exception>
#include <utility>
#include <vector>

#include "tank/config/fault_table.hpp"
#include "tank/config/json_reader.hpp"
#include "tank/config/keys.hpp"
#include "tank/control/controller.hpp"
#include "tank/experiment/fault_emulation.hpp"

namespace tank::daemon {

namespace {

using config::Json;
using config::ObjectReader;
using config::Problems;
using config::Range;
using Out = nlohmann::ordered_json;

// parse_json prefixes its problems with the origin; a request has none worth naming.
constexpr std::string_view kOrigin = "request";

std::string dump(const Out& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

std::string join(const std::vector<std::string>& parts) {
  std::string s;
  for (const auto& p : parts) {
    if (!s.empty()) s += "; ";
    s += p;
  }
  return s;
}

CommandResult fail(std::string_view message) {
  CommandResult r;
  r.ok = false;
  r.response = error_response(message);
  return r;
}

CommandResult fail(const Problems& problems) { return fail(join(problems.list())); }

CommandResult succeed(const Out& body, std::optional<RtCommand> rt = std::nullopt) {
  CommandResult r;
  r.ok = true;
  r.response = dump(body);
  r.rt = std::move(rt);
  return r;
}

Out header(std::string_view cmd) {
  Out o = Out::object();
  o["ok"] = true;
  o["cmd"] = cmd;
  return o;
}

std::string known_commands(const CommandContext& ctx) {
  std::string s =
      "set_setpoint, set_mode, status, reload, inject_fault, clear_faults, acknowledge, experiment_start, "
      "experiment_abort";
  if (ctx.test_hooks) s += ", stall_loop";
  return s;
}

const char* driver_name(const config::Config& c) {
  return c.driver.type == config::DriverType::socketcan ? "socketcan" : "sim";
}

CommandResult set_setpoint(ObjectReader& r, Problems& problems, const config::Config& cfg) {
  const Range range = Range::closed(cfg.commands.setpoint_min_m, cfg.commands.setpoint_max_m);
  double value = 0.0;
  r.required_number("value", value, range);
  r.finish();
  if (!problems.empty()) return fail(problems);
  RtCommand c;
  c.type = RtCommand::Type::set_setpoint;
  c.setpoint_m = value;
  Out o = header("set_setpoint");
  o["setpoint_m"] = value;
  return succeed(o, c);
}

CommandResult set_mode(ObjectReader& r, Problems& problems) {
  std::size_t index = 0;
  r.choice("value", control::kControlModeNames, index, true);
  r.finish();
  if (!problems.empty()) return fail(problems);
  RtCommand c;
  c.type = RtCommand::Type::set_mode;
  c.mode = static_cast<control::ControlMode>(index);  // the names are in ControlMode's order
  Out o = header("set_mode");
  o["mode"] = control::to_string(c.mode);
  return succeed(o, c);
}

CommandResult status(ObjectReader& r, Problems& problems, const CommandContext& ctx) {
  r.finish();
  if (!problems.empty()) return fail(problems);
  if (!ctx.status) return fail("status is not available");
  Out o = header("status");
  o["status"] = Out(ctx.status());
  return succeed(o);
}

CommandResult reload(ObjectReader& r, Problems& problems, const CommandContext& ctx) {
  r.finish();
  if (!problems.empty()) return fail(problems);
  if (!ctx.reload) return fail("reload is not available");
  return reload_response(ctx.reload());
}

CommandResult inject_fault(ObjectReader& r, Problems& problems) {
  const Json* fault = r.raw("fault");
  if (fault == nullptr) problems.add("fault is required (a fault object)");
  r.finish();
  if (!problems.empty()) return fail(problems);
  config::FaultSpec spec;
  try {
    spec = config::parse_fault(fault->dump(), "fault");
  } catch (const config::ConfigError& e) {
    return fail(join(e.problems()));
  }
  RtCommand c;
  c.type = RtCommand::Type::inject_fault;
  c.fault = spec;
  Out o = header("inject_fault");
  o["fault"] = fault_to_json(spec);
  return succeed(o, c);
}

CommandResult clear_faults(ObjectReader& r, Problems& problems) {
  r.finish();
  if (!problems.empty()) return fail(problems);
  RtCommand c;
  c.type = RtCommand::Type::clear_faults;
  return succeed(header("clear_faults"), c);
}

// Answered once the RT loop has applied it (acknowledge_response): only the
// loop knows whether a state was latched.
CommandResult acknowledge(ObjectReader& r, Problems& problems) {
  r.finish();
  if (!problems.empty()) return fail(problems);
  RtCommand c;
  c.type = RtCommand::Type::acknowledge;
  CommandResult res = succeed(header("acknowledge"), c);
  res.await_outcome = true;
  return res;
}

CommandResult experiment_start(ObjectReader& r, Problems& problems, const CommandContext& ctx) {
  const Json* experiment = r.raw("experiment");
  if (experiment == nullptr) problems.add("experiment is required (an experiment file's object)");
  std::string origin = "experiment";
  r.string("origin", origin);
  r.finish();
  if (!problems.empty()) return fail(problems);
  if (!ctx.start_experiment) return fail("experiments are not available");
  config::LiveExperiment live;
  try {
    live = config::parse_live_experiment(*ctx.config, experiment->dump(), origin);
  } catch (const config::ConfigError& e) {
    return experiment_rejected(e.problems());
  }
  if (live.scenario.name.empty()) live.scenario.name = origin;
  const std::vector<std::string> fault_problems = experiment_fault_problems(*ctx.config, ctx.sim_driver, live);
  if (!fault_problems.empty()) return experiment_rejected(fault_problems);
  return ctx.start_experiment(live, origin);
}

CommandResult experiment_abort(ObjectReader& r, Problems& problems, const CommandContext& ctx) {
  r.finish();
  if (!problems.empty()) return fail(problems);
  if (!ctx.abort_experiment) return fail("experiments are not available");
  return ctx.abort_experiment();
}

CommandResult stall_loop(ObjectReader& r, Problems& problems) {
  double seconds = 0.0;
  r.required_number("seconds", seconds, Range::open_closed(0.0, 60.0));
  r.finish();
  if (!problems.empty()) return fail(problems);
  RtCommand c;
  c.type = RtCommand::Type::stall_loop;
  c.stall_ns = std::llround(seconds * 1.0e9);
  Out o = header("stall_loop");
  o["seconds"] = seconds;
  return succeed(o, c);
}

CommandResult dispatch(std::string_view line, const CommandContext& ctx) {
  if (ctx.config == nullptr) return fail("internal error: no configuration");
  const config::Config& cfg = *ctx.config;

  Problems problems;
  Json doc;
  if (!config::parse_json(line, kOrigin, doc, problems)) {
    std::vector<std::string> list = problems.take();
    const std::string prefix = std::string(kOrigin) + ": ";
    for (auto& p : list) {
      if (p.starts_with(prefix)) p.erase(0, prefix.size());
    }
    return fail(join(list));
  }
  if (!doc.is_object()) return fail("request must be a JSON object, got " + config::describe(doc));

  ObjectReader r(&doc, "", problems);
  const Json* cmd = r.raw("cmd");
  if (cmd == nullptr) return fail("cmd is required (one of " + known_commands(ctx) + ")");
  if (!cmd->is_string()) return fail("cmd must be a string, got " + config::describe(*cmd));
  const std::string& name = cmd->get_ref<const std::string&>();

  // While an experiment plays, what would change its run under it is
  // refused: its schedule holds the setpoint and the law, and its faults are
  // its own (a reload is refused by the daemon's reload, for SIGHUP too).
  if (ctx.running_experiment) {
    const char* holds = nullptr;
    if (name == "set_setpoint" || name == "set_mode") holds = "it holds the setpoint and the law";
    if (name == "inject_fault" || name == "clear_faults") holds = "its faults are the experiment's own";
    if (holds != nullptr) {
      if (const std::optional<std::string> running = ctx.running_experiment()) {
        return fail(name + " is refused while the experiment " + config::describe(Json(*running)) + " runs: " +
                    holds + " (tankctl experiment abort ends it)");
      }
    }
  }
  if (name == "set_setpoint") return set_setpoint(r, problems, cfg);
  if (name == "set_mode") return set_mode(r, problems);
  if (name == "experiment_start") return experiment_start(r, problems, ctx);
  if (name == "experiment_abort") return experiment_abort(r, problems, ctx);
  if (name == "status") return status(r, problems, ctx);
  if (name == "reload") return reload(r, problems, ctx);
  if (name == "acknowledge") return acknowledge(r, problems);
  if (name == "inject_fault" || name == "clear_faults") {
    // Checked before the arguments: on real hardware there is nothing to validate against.
    if (!ctx.sim_driver) return fail(name + " needs the sim driver (driver.type is " + driver_name(cfg) + ")");
    return name == "inject_fault" ? inject_fault(r, problems) : clear_faults(r, problems);
  }
  if (name == "stall_loop") {
    if (!ctx.test_hooks) return fail("stall_loop is a test hook: it needs loop.test_hooks = true");
    return stall_loop(r, problems);
  }
  return fail("unknown command " + config::describe(*cmd) + " (known: " + known_commands(ctx) + ")");
}

}  // namespace

std::string error_response(std::string_view message) {
  Out o = Out::object();
  o["ok"] = false;
  o["error"] = message;
  return dump(o);
}

CommandResult reload_response(const ReloadResult& r) {
  if (!r.ok()) {
    Out o = Out::object();
    o["ok"] = false;
    o["error"] = "reload rejected: " + join(r.problems);
    o["config"] = r.config_path;
    o["problems"] = r.problems;
    CommandResult res;
    res.ok = false;
    res.response = dump(o);
    return res;
  }
  Out applied = Out::array();
  Out restart = Out::array();
  for (const config::KeyChange& c : r.changes) {
    // KeyChange carries the values as JSON text; the answer carries them as JSON.
    Out change = Out::object();
    change["key"] = c.key;
    change["old"] = Out::parse(c.old_value, nullptr, false);
    change["new"] = Out::parse(c.new_value, nullptr, false);
    if (change["old"].is_discarded()) change["old"] = c.old_value;
    if (change["new"].is_discarded()) change["new"] = c.new_value;
    (c.reloadable ? applied : restart).push_back(std::move(change));
  }
  Out o = header("reload");
  o["config"] = r.config_path;
  o["applied"] = std::move(applied);
  o["restart_required"] = std::move(restart);
  return succeed(o);
}

CommandResult acknowledge_response(const AcknowledgeOutcome& o) {
  if (!o.released) {
    return fail(std::string("nothing to acknowledge: no safety state is latched (state ") + control::to_string(o.state) +
                ")");
  }
  Out out = header("acknowledge");
  if (o.released_state) {
    out["released"] = control::to_string(*o.released_state);
  } else {
    out["released"] = nullptr;  // its transition was not seen (events lost)
  }
  if (o.fault_class) out["fault_class"] = control::to_string(*o.fault_class);
  out["cycle"] = o.cycle;
  return succeed(out);
}

std::vector<std::string> experiment_fault_problems(const config::Config& running, bool fault_injector,
                                                   const config::LiveExperiment& live) {
  std::vector<std::string> problems;
  if (fault_injector) return problems;  // the simulated plant plays every plant fault
  const std::string driver = driver_name(running);
  for (std::size_t i = 0; i < live.scenario.faults.size(); ++i) {
    const config::FaultType type = live.scenario.faults[i].type;
    const std::string path = "faults[" + std::to_string(i) + "].type";
    const std::string name = config::to_string(type);
    if (!experiment::emulable(type)) {
      problems.push_back(path + ": tankd cannot emulate " + name + " on driver " + driver + ": " +
                         experiment::why_not_emulable(type) + " (run it on tank-sim or tankd's sim driver)");
    } else if (!running.experiment.allow_fault_emulation) {
      problems.push_back(path + ": " + name + " would be emulated by tankd on driver " + driver +
                         ", which needs experiment.allow_fault_emulation = true (it is false)");
    }
  }
  return problems;
}

CommandResult experiment_rejected(const std::vector<std::string>& problems) {
  Out o = Out::object();
  o["ok"] = false;
  o["error"] = "experiment rejected: " + join(problems);
  o["problems"] = problems;
  CommandResult res;
  res.ok = false;
  res.response = dump(o);
  return res;
}

nlohmann::ordered_json fault_to_json(const config::FaultSpec& f) {
  // The type's parameters as its row of the fault table lists them.
  Out params = Out::object();
  for (const auto& p : config::fault_info(f.type).params) params[std::string(p.key)] = f.*p.field;
  Out o = Out::object();
  o["type"] = config::to_string(f.type);
  o["start_s"] = f.start_s;
  if (std::isinf(f.end_s)) {
    o["end_s"] = nullptr;
  } else {
    o["end_s"] = f.end_s;
  }
  o["params"] = std::move(params);
  return o;
}

CommandResult handle_command(std::string_view line, const CommandContext& ctx) {
  try {
    return dispatch(line, ctx);
  } catch (const std::exception& e) {
    return fail(std::string("internal error: ") + e.what());
  } catch (...) {
    return fail("internal error");
  }
}

}  // namespace tank::daemon
