// The command-line conventions every tankd binary follows (tankd, tankctl,
// tank-sim, tank-plant, and any new one), in one place:
//
//   --help, -h       help on stdout, exit 0 (CLI11's own)
//   --version        "NAME VERSION" on stdout, exit 0 (the project's one version)
//   --help-all       help of every subcommand too (programs with subcommands)
//   a usage error    one line on stderr that names what was wrong and what is
//                    valid, then "Try 'NAME --help'.", exit 2 (kExitUsage):
//                      NAME: unknown command 'frobnicate' (commands: status, watch)
//                      NAME: unknown option '--frob' (options: --config, --help, --version)
//                      NAME watch: unknown option '--frob' (options of watch: --every, --json;
//                                  global options: --socket)
//                      NAME record: FILE is required
//
// Use:
//   CLI::App app{"NAME: what it does"};
//   tank::cli::apply_conventions(app, "NAME");
//   ... add options and subcommands ...
//   if (const auto rc = tank::cli::parse(app, argc, argv)) return *rc;
//
// Header plus a small library (tank::cli) on CLI11 and tank::sys.
#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

namespace tank::cli {

// Names the program, adds --version (and --help-all once subcommands exist:
// call it before or after adding them, parse() adds what is missing).
void apply_conventions(CLI::App& app, const std::string& name);

// Parses argv. Returns std::nullopt when the program should go on; otherwise
// the exit status, after printing: 0 for --help / --help-all / --version
// (stdout), 2 for a usage error (stderr, see above).
std::optional<int> parse(CLI::App& app, int argc, const char* const* argv);

// The usage-error line for `e` raised while parsing `app` (without the
// "Try ..." hint), e.g. "tankctl: unknown command 'frobnicate' (commands: ...)".
std::string usage_message(const CLI::App& app, const CLI::ParseError& e);

// The option names `app` itself knows ("--config", "-h", ...), in the order
// they were added; positionals are left out.
std::string option_list(const CLI::App& app);
// The names of `app`'s subcommands, comma-separated.
std::string command_list(const CLI::App& app);

}  // namespace tank::cli
