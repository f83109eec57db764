// tankctl: the command-line client of tankd. Talks to the command socket (one
// JSON request line, one JSON response line) and reads the telemetry socket
// (NDJSON, one line per sample; see config/telemetry.schema.json). Each
// subcommand family is a file of its own (tankctl.hpp); this one parses the
// command line and runs the command given.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "tank/cli/conventions.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"

namespace {

using namespace tank::tankctl;

constexpr const char* kFooter = R"(Sockets:
  Defaults are /run/tankd/control.sock and /run/tankd/telemetry.sock; with
  TANKD_RUNTIME_DIR=DIR in the environment, DIR/control.sock and
  DIR/telemetry.sock. --control-socket / --telemetry-socket set either one;
  --socket sets the one the command uses (status, setpoint, mode,
  acknowledge, reload, inject-fault, clear-faults, experiment abort: control;
  watch, record: telemetry; experiment run uses both).

Exit status:
  0   success (watch, record: also when tankd stopped cleanly; experiment
      run: the experiment completed)
  1   tankd refused the command (its error is printed; reload: every problem;
      acknowledge: nothing was latched; experiment run: it did not complete)
  2   usage error (unknown command or option, bad arguments, bad JSON)
  69  tankd is not running (the socket is missing or nobody listens)
  74  I/O error (connection lost, no or malformed response, file errors)
  77  permission denied on the socket, or tankd does not authorize you
  78  experiment run: the experiment file has problems (each is printed)
  130 experiment run: interrupted (SIGINT/SIGTERM; the experiment is aborted)

See tankctl(1).
)";

std::string runtime_dir() {
  const char* dir = std::getenv("TANKD_RUNTIME_DIR");
  if (dir != nullptr && *dir != '\0') {
    std::string d = dir;
    while (d.size() > 1 && d.back() == '/') d.pop_back();
    return d;
  }
  return "/run/tankd";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tankctl: control and watch tankd, the water tank level controller"};
  tank::cli::apply_conventions(app, "tankctl");
  app.footer(kFooter);
  app.require_subcommand(1);
  app.fallthrough();  // global options may also follow the command

  const std::string dir = runtime_dir();
  Sockets sockets{dir + "/control.sock", dir + "/telemetry.sock"};
  std::string socket_override;
  app.add_option("--socket", socket_override, "Socket of the command's own kind (overrides the two below)");
  app.add_option("--control-socket", sockets.control, "Command socket")->capture_default_str();
  app.add_option("--telemetry-socket", sockets.telemetry, "Telemetry socket")->capture_default_str();

  Commands commands;
  add_status(app, commands);
  add_reload(app, commands);
  add_watch(app, commands);
  add_record(app, commands);
  add_loop_commands(app, commands);
  add_fault_commands(app, commands);
  add_experiment(app, commands);
  add_dbc(app, commands);

  if (const auto rc = tank::cli::parse(app, argc, argv)) return *rc;
  if (!socket_override.empty()) sockets = Sockets{socket_override, socket_override};

  try {
    for (const Command& c : commands) {
      if (*c.app) return c.run(sockets);
    }
  } catch (const Failure& f) {
    std::fflush(stdout);
    std::fprintf(stderr, "tankctl: %s\n", f.what());
    return f.exit_code();
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "tankctl: %s\n", e.what());
    return tank::sys::kExitIo;
  }
  return tank::sys::kExitUsage;
}
