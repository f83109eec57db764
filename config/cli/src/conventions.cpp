#include "tank/cli/conventions.hpp"

#include <iostream>
#include <string_view>
#include <vector>

#include "tank/sys/exit_codes.hpp"

namespace tank::cli {

namespace {

std::vector<const CLI::App*> all_subcommands(const CLI::App& app) {
  return app.get_subcommands([](const CLI::App*) { return true; });
}

// The innermost subcommand the parser entered (the app itself if none).
const CLI::App& deepest(const CLI::App& app) {
  const CLI::App* at = &app;
  for (;;) {
    const auto parsed = at->get_subcommands();
    if (parsed.empty()) return *at;
    at = parsed.back();
  }
}

// "tankctl" or "tankctl record": the program and the subcommand path.
std::string scope_name(const CLI::App& scope) {
  std::vector<std::string> parts;
  for (const CLI::App* a = &scope; a != nullptr; a = a->get_parent()) parts.insert(parts.begin(), a->get_name());
  std::string s;
  for (const auto& p : parts) {
    if (!s.empty()) s += ' ';
    s += p;
  }
  return s;
}

std::string first_remaining(const CLI::App& app) {
  const auto rest = app.remaining(true);
  return rest.empty() ? std::string() : rest.front();
}

// What the user can type at `scope`: its options, its parents' (inherited
// through fallthrough) and, where it has them, its commands.
std::string valid_here(const CLI::App& scope, bool with_commands) {
  std::string s;
  const std::string own = option_list(scope);
  const bool top = scope.get_parent() == nullptr;
  if (!own.empty()) s += (top ? "options: " : "options of " + scope.get_name() + ": ") + own;
  if (!top) {
    std::string global = option_list(*scope.get_parent());
    if (!global.empty()) s += (s.empty() ? "" : "; ") + std::string("global options: ") + global;
  }
  if (with_commands && !all_subcommands(scope).empty()) {
    s += (s.empty() ? "" : "; ") + std::string("commands: ") + command_list(scope);
  }
  return s;
}

}  // namespace

void apply_conventions(CLI::App& app, const std::string& name) {
  app.name(name);
  if (app.get_version_ptr() == nullptr) {
    app.set_version_flag("--version", name + " " + TANK_VERSION, "Print the version and exit");
  }
}

std::string option_list(const CLI::App& app) {
  std::string s;
  for (const CLI::Option* o : app.get_options()) {
    if (!o->nonpositional()) continue;
    const std::string n = o->get_lnames().empty() ? "-" + o->get_snames().front() : "--" + o->get_lnames().front();
    if (!s.empty()) s += ", ";
    s += n;
  }
  return s;
}

std::string command_list(const CLI::App& app) {
  std::string s;
  for (const CLI::App* sub : all_subcommands(app)) {
    if (!s.empty()) s += ", ";
    s += sub->get_name();
  }
  return s;
}

std::string usage_message(const CLI::App& app, const CLI::ParseError& e) {
  const CLI::App& scope = deepest(app);
  const std::string where = scope_name(scope);
  std::string arg = first_remaining(app);
  const bool is_option = arg.size() > 1 && arg[0] == '-';
  if (is_option) arg = arg.substr(0, arg.find('='));
  // The scope (the program, or a command of commands such as `tankctl experiment`) wants one of its commands.
  const bool wants_command = !all_subcommands(scope).empty() && scope.get_subcommands().empty();

  // An argument the parser could not place is the real mistake, even when
  // CLI11 reports a missing required option first (tank-plant --bogus).
  if (dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr ||
      (dynamic_cast<const CLI::RequiredError*>(&e) != nullptr && !arg.empty())) {
    if (is_option) return where + ": unknown option '" + arg + "' (" + valid_here(scope, wants_command) + ")";
    if (wants_command) return where + ": unknown command '" + arg + "' (commands: " + command_list(scope) + ")";
    bool takes_positionals = false;
    for (const CLI::Option* o : scope.get_options()) takes_positionals |= !o->nonpositional();
    return where + ": unexpected argument '" + arg + "' (" +
           (takes_positionals ? std::string("too many arguments") : scope.get_name() + " takes no arguments") + ")";
  }
  if (wants_command && dynamic_cast<const CLI::RequiredError*>(&e) != nullptr) {
    return where + ": a command is required (commands: " + command_list(scope) + ")";
  }
  return where + ": " + e.what();
}

std::optional<int> parse(CLI::App& app, int argc, const char* const* argv) {
  if (app.get_help_all_ptr() == nullptr && !all_subcommands(app).empty()) {
    app.set_help_all_flag("--help-all", "Print the help of every command and exit");
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    app.exit(e);
    return sys::kExitOk;
  } catch (const CLI::CallForAllHelp& e) {
    app.exit(e);
    return sys::kExitOk;
  } catch (const CLI::CallForVersion& e) {
    app.exit(e);
    return sys::kExitOk;
  } catch (const CLI::ParseError& e) {
    std::cerr << usage_message(app, e) << "\nTry '" << scope_name(deepest(app)) << " --help'.\n";
    return sys::kExitUsage;
  }
  return std::nullopt;
}

}  // namespace tank::cli
