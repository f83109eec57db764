// tankctl setpoint, mode and acknowledge: one command to the RT loop each,
// tankd's reply printed as JSON.
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "tank/control/control_mode.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"

namespace tank::tankctl {

int print_reply(const std::string& control_socket, const json& request) {
  const json resp = ipc::command(control_socket, request);
  std::printf("%s\n", resp.dump(2).c_str());
  return sys::kExitOk;
}

void add_loop_commands(CLI::App& app, Commands& out) {
  auto* setpoint = app.add_subcommand("setpoint", "Set the level setpoint [m]");
  auto setpoint_m = std::make_shared<double>(0.0);
  setpoint->add_option("VALUE", *setpoint_m, "Setpoint in metres")->required();
  out.push_back({setpoint, [setpoint_m](const Sockets& s) {
                   if (!std::isfinite(*setpoint_m)) throw Failure(sys::kExitUsage, "setpoint must be a finite number");
                   return print_reply(s.control, json{{"cmd", "set_setpoint"}, {"value", *setpoint_m}});
                 }});

  auto* mode = app.add_subcommand("mode", "Select the control law");
  auto mode_name = std::make_shared<std::string>();
  const std::vector<std::string> modes(control::kControlModeNames.begin(), control::kControlModeNames.end());
  // "nominal, ftc or active_ftc", from the law table.
  std::string laws;
  for (std::size_t i = 0; i < modes.size(); ++i) laws += (i == 0 ? "" : i + 1 == modes.size() ? " or " : ", ") + modes[i];
  mode->add_option("MODE", *mode_name, laws)->required()->check(CLI::IsMember(modes));
  out.push_back({mode, [mode_name](const Sockets& s) {
                   return print_reply(s.control, json{{"cmd", "set_mode"}, {"value", *mode_name}});
                 }});

  // Answered once the RT loop has applied it: the reply names the state
  // released; nothing latched is an error (exit 1).
  auto* ack = app.add_subcommand("acknowledge",
                                 "Release the latched safety state once its cause is fixed (the reply names it)");
  out.push_back({ack, [](const Sockets& s) { return print_reply(s.control, json{{"cmd", "acknowledge"}}); }});
}

}  // namespace tank::tankctl
