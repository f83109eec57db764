// The command protocol of tankd's control socket, as a pure function: one
// request line in, one response line (and at most one RtCommand for the RT
// thread) out. No sockets, no clock, no global state, so every request and
// its exact answer can be tested in a table.
//
// A request is one JSON object with "cmd":
//   {"cmd":"set_setpoint","value":0.35}      -> RtCommand set_setpoint
//   {"cmd":"set_mode","value":"ftc"}         -> RtCommand set_mode (a law of control::kControlModes)
//   {"cmd":"status"}                         -> the daemon's status object, no RtCommand
//   {"cmd":"inject_fault","fault":{...}}     -> sim driver only; a scenario fault object
//   {"cmd":"clear_faults"}                   -> sim driver only
//   {"cmd":"stall_loop","seconds":S}         -> loop.test_hooks only; S in (0, 60]
//   {"cmd":"acknowledge"}                    -> RtCommand acknowledge: releases a latched safety
//                                               state; answered once the RT loop applied it
//                                               (acknowledge_response), not at once
//   {"cmd":"experiment_start","experiment":{...},"origin":NAME}
//                                            -> an experiment file's object (config/experiments/*.json),
//                                               judged against the running configuration
//                                               (parse_live_experiment) and its faults against the
//                                               driver (experiment_fault_problems); started by the
//                                               daemon's start_experiment hook, or
//                                               {"ok":false,"error":...,"problems":[...]}
//   {"cmd":"experiment_abort"}               -> ends the running experiment (the abort_experiment hook)
//   {"cmd":"reload"}                         -> re-reads the config file (the daemon's reload
//                                               callback validates and applies it); the answer
//                                               lists what changed and what needs a restart, or
//                                               {"ok":false,"error":...,"problems":[...]} with
//                                               every problem when the file is rejected
// A success is {"ok":true,"cmd":...,...}; a failure is
// {"ok":false,"error":"..."} naming every problem (joined with "; ") and
// carries no RtCommand: a rejected request changes nothing. Unknown keys are
// errors, as in the config files.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/config/config.hpp"
#include "tank/config/keys.hpp"
#include "tank/daemon/rt_types.hpp"

namespace tank::daemon {

// What a reload did: rejected (problems non-empty: nothing changed), or
// applied, with every key that differs from the running configuration
// (KeyChange::reloadable false: it takes effect only after a restart).
struct ReloadResult {
  std::string config_path;
  std::vector<std::string> problems;
  std::vector<config::KeyChange> changes;
  bool ok() const noexcept { return problems.empty(); }
};

struct CommandResult {
  std::string response;            // one JSON object, no trailing newline
  std::optional<RtCommand> rt;     // what to forward to the RT thread; empty on error
  bool ok{true};                   // false: response is an {"ok":false,...} error
  // The answer depends on what the RT loop finds (acknowledge): once `rt` is
  // queued, the connection waits for the loop's outcome, which replaces
  // `response` (CommandStream::complete).
  bool await_outcome{false};
};

struct CommandContext {
  const config::Config* config{nullptr};  // setpoint limits, driver type; required
  bool sim_driver{false};                 // inject_fault / clear_faults allowed
  bool test_hooks{false};                 // stall_loop allowed (loop.test_hooks)
  std::function<nlohmann::json()> status;  // the daemon's status object, for "status"
  std::function<ReloadResult()> reload;    // re-read and apply the config file, for "reload"
  // experiment_start, once the experiment is judged valid: hands it to the
  // RT loop, or refuses (one already runs, the safety layer is in a fault state).
  std::function<CommandResult(const config::LiveExperiment&, const std::string& origin)> start_experiment;
  std::function<CommandResult()> abort_experiment;  // experiment_abort
  // The name of the experiment the loop plays, if one: set_setpoint and set_mode are refused meanwhile.
  std::function<std::optional<std::string>()> running_experiment;
};

// What the RT loop did with an acknowledge (its command_applied or
// command_rejected event, and what the I/O thread saw of the latched state).
struct AcknowledgeOutcome {
  bool released{false};                                // applied: a latched state was released
  std::optional<control::SafetyState> released_state;  // which (unknown when its transition event was lost)
  std::optional<control::FaultClass> fault_class;      // the diagnosis's class until then, when reported
  control::SafetyState state{control::SafetyState::running};  // the state when nothing was latched
  std::uint64_t cycle{0};
};

// Never throws: an internal failure (e.g. the status callback throwing) is an
// error response.
CommandResult handle_command(std::string_view line, const CommandContext& ctx);

// {"ok":false,"error":<message>} (no newline); invalid UTF-8 is replaced.
std::string error_response(std::string_view message);

// The answer to {"cmd":"reload"} for `r` (no newline):
//   {"ok":true,"cmd":"reload","config":PATH,"applied":[{"key":K,"old":V,"new":V}...],
//    "restart_required":[{"key":K,"old":V,"new":V}...]}
//   {"ok":false,"error":"reload rejected: P1; P2","config":PATH,"problems":[P1,P2]}
CommandResult reload_response(const ReloadResult& r);

// The answer to {"cmd":"acknowledge"}, from the loop's outcome (no newline):
//   {"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":N}
//     (+ "fault_class" when the loop reported the class it cleared)
//   {"ok":false,"error":"nothing to acknowledge: no safety state is latched (state running)"}
CommandResult acknowledge_response(const AcknowledgeOutcome& outcome);

// Whether the daemon can play `live`'s faults: on a driver with a
// FaultInjector (`fault_injector`: the sim driver) every plant fault is; on
// any other driver only the emulable ones (tank/experiment/fault_emulation.hpp)
// and only with experiment.allow_fault_emulation. Every problem names the
// fault's key path (faults[2].type) and why.
std::vector<std::string> experiment_fault_problems(const config::Config& running, bool fault_injector,
                                                   const config::LiveExperiment& live);

// {"ok":false,"error":"experiment rejected: P1; P2","problems":[P1,P2]} (no newline).
CommandResult experiment_rejected(const std::vector<std::string>& problems);

// The normalized echo of a fault: {"type":..,"start_s":..,"end_s":<number or
// null when infinite>,"params":{<the type's parameters>}}.
nlohmann::ordered_json fault_to_json(const config::FaultSpec& fault);

}  // namespace tank::daemon
