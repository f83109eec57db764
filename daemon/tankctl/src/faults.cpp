// tankctl inject-fault and clear-faults: plant faults on the simulated driver.
#include <memory>
#include <utility>

#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"

namespace tank::tankctl {

void add_fault_commands(CLI::App& app, Commands& out) {
  auto* inject = app.add_subcommand("inject-fault", "Inject a plant fault (simulated driver only)");
  auto fault_text = std::make_shared<std::string>();
  inject->add_option("JSON", *fault_text,
                     R"(Fault object as in a scenario, e.g. '{"type":"leak","area_m2":5e-6,"start_s":0}')")
      ->required();
  out.push_back({inject, [fault_text](const Sockets& s) {
                   json fault = json::parse(*fault_text, nullptr, false);
                   if (fault.is_discarded() || !fault.is_object()) {
                     throw Failure(sys::kExitUsage, "inject-fault: JSON must be one object, got: " + *fault_text);
                   }
                   return print_reply(s.control, json{{"cmd", "inject_fault"}, {"fault", std::move(fault)}});
                 }});

  auto* clear = app.add_subcommand("clear-faults", "Remove every injected fault");
  out.push_back({clear, [](const Sockets& s) { return print_reply(s.control, json{{"cmd", "clear_faults"}}); }});
}

}  // namespace tank::tankctl
