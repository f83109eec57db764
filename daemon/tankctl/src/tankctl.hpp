// tankctl's parts: each subcommand family registers its CLI11 subcommand(s)
// and what runs them; main.cpp parses and runs the one given. Every family
// talks to tankd through tank::ipc's Client.
#pragma once

#include <functional>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "tank/ipc/client.hpp"

namespace tank::tankctl {

using nlohmann::json;

// Ends the command with an exit status (tank::sys's codes) and a message for
// stderr; tank::ipc's failures are of the same type.
using Failure = ipc::ClientError;

// strerror's text for `err`.
inline std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

// The sockets after parsing: the defaults, or --control-socket,
// --telemetry-socket, --socket.
struct Sockets {
  std::string control;
  std::string telemetry;
};

// A subcommand and what runs it (its exit status).
struct Command {
  CLI::App* app;
  std::function<int(const Sockets&)> run;
};
using Commands = std::vector<Command>;

// Each adds its subcommands to `app`, in the order --help lists them.
void add_status(CLI::App& app, Commands& out);         // status.cpp
void add_reload(CLI::App& app, Commands& out);         // reload.cpp
void add_watch(CLI::App& app, Commands& out);          // watch.cpp
void add_record(CLI::App& app, Commands& out);         // record.cpp
void add_loop_commands(CLI::App& app, Commands& out);  // commands.cpp: setpoint, mode, acknowledge
void add_fault_commands(CLI::App& app, Commands& out); // faults.cpp: inject-fault, clear-faults
void add_experiment(CLI::App& app, Commands& out);     // experiment.cpp: experiment run, experiment abort
void add_dbc(CLI::App& app, Commands& out);            // dbc.cpp

// Sends `request` to the command socket and prints tankd's reply as indented
// JSON (ok:false is a Failure).
int print_reply(const std::string& control_socket, const json& request);

}  // namespace tank::tankctl
