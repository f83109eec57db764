// tank::cli: the command-line conventions every binary shares (help, version,
// usage errors that name what is wrong and what is valid, exit codes).
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "tank/cli/conventions.hpp"
#include "tank/sys/exit_codes.hpp"

namespace {

// A program shaped like tankctl: global options, subcommands with their own.
struct Ctl {
  CLI::App app{"ctl: test program"};
  std::string socket;
  bool json = false;
  std::string file;
  Ctl() {
    tank::cli::apply_conventions(app, "ctl");
    app.require_subcommand(1);
    app.fallthrough();
    app.add_option("--socket", socket, "socket");
    app.add_subcommand("status", "status")->add_flag("--json", json, "json");
    app.add_subcommand("record", "record")->add_option("FILE", file, "file")->required();
  }
};

// A program shaped like tankd: options only.
struct Daemon {
  CLI::App app{"daemon: test program"};
  std::string config;
  Daemon() {
    tank::cli::apply_conventions(app, "daemon");
    app.add_option("--config", config, "config");
  }
};

struct Outcome {
  std::optional<int> rc;
  std::string out;
  std::string err;
};

template <typename P>
Outcome run(std::vector<std::string> args) {
  P p;
  std::vector<const char*> argv{"prog"};
  for (const auto& a : args) argv.push_back(a.c_str());
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  Outcome o;
  o.rc = tank::cli::parse(p.app, static_cast<int>(argv.size()), argv.data());
  o.out = testing::internal::GetCapturedStdout();
  o.err = testing::internal::GetCapturedStderr();
  return o;
}

TEST(CliConventions, HelpAndVersionExitZeroOnStdout) {
  for (const auto& args : std::vector<std::vector<std::string>>{{"--help"}, {"-h"}, {"--help-all"}}) {
    const Outcome o = run<Ctl>(args);
    ASSERT_TRUE(o.rc.has_value()) << args[0];
    EXPECT_EQ(*o.rc, 0) << args[0];
    EXPECT_NE(o.out.find("--socket"), std::string::npos) << o.out;
    EXPECT_EQ(o.err, "");
  }
  // After a subcommand: that subcommand's help.
  const Outcome sub = run<Ctl>({"status", "--help"});
  EXPECT_EQ(sub.rc, std::optional<int>(0));
  EXPECT_NE(sub.out.find("--json"), std::string::npos) << sub.out;
  // --help-all includes every subcommand's options.
  EXPECT_NE(run<Ctl>({"--help-all"}).out.find("--json"), std::string::npos);
  const Outcome v = run<Ctl>({"--version"});
  EXPECT_EQ(v.rc, std::optional<int>(0));
  EXPECT_EQ(v.out, std::string("ctl ") + TANK_VERSION + "\n");
  const Outcome dv = run<Daemon>({"--version"});
  EXPECT_EQ(dv.rc, std::optional<int>(0));
  EXPECT_EQ(dv.out, std::string("daemon ") + TANK_VERSION + "\n");
  // --help-all only where there are subcommands.
  EXPECT_EQ(run<Daemon>({"--help-all"}).rc, std::optional<int>(tank::sys::kExitUsage));
}

TEST(CliConventions, UsageErrorsNameWhatIsWrongAndWhatIsValid) {
  struct Case {
    std::vector<std::string> args;
    std::string first_line;
  };
  const std::vector<Case> ctl_cases{
      {{"frobnicate"}, "ctl: unknown command 'frobnicate' (commands: status, record)"},
      {{}, "ctl: a command is required (commands: status, record)"},
      {{"--frob"},
       "ctl: unknown option '--frob' (options: --help, --version, --socket, --help-all; commands: status, "
       "record)"},
      {{"status", "--frob=1"},
       "ctl status: unknown option '--frob' (options of status: --help, --json; global options: --help, --version, "
       "--socket, --help-all)"},
      {{"status", "extra"}, "ctl status: unexpected argument 'extra' (status takes no arguments)"},
      {{"record", "a", "b"}, "ctl record: unexpected argument 'b' (too many arguments)"},
      {{"record"}, "ctl record: FILE is required"},
      {{"--socket"}, "ctl: --socket: 1 required TEXT missing"},
  };
  for (const auto& c : ctl_cases) {
    const Outcome o = run<Ctl>(c.args);
    ASSERT_TRUE(o.rc.has_value());
    EXPECT_EQ(*o.rc, tank::sys::kExitUsage);
    // The hint names the scope of the mistake: "ctl --help" or "ctl status --help".
    EXPECT_EQ(o.err, c.first_line + "\nTry '" + c.first_line.substr(0, c.first_line.find(':')) + " --help'.\n");
    EXPECT_EQ(o.out, "");
  }
  const Outcome d = run<Daemon>({"--frob"});
  EXPECT_EQ(d.rc, std::optional<int>(tank::sys::kExitUsage));
  EXPECT_EQ(d.err, "daemon: unknown option '--frob' (options: --help, --version, --config)\nTry 'daemon --help'.\n");
  const Outcome dp = run<Daemon>({"stray"});
  EXPECT_EQ(dp.err, "daemon: unexpected argument 'stray' (daemon takes no arguments)\nTry 'daemon --help'.\n");
}

TEST(CliConventions, ValidCommandLinesGoOn) {
  EXPECT_FALSE(run<Ctl>({"status", "--json"}).rc.has_value());
  EXPECT_FALSE(run<Ctl>({"record", "f", "--socket", "s"}).rc.has_value());
  EXPECT_FALSE(run<Daemon>({"--config", "x"}).rc.has_value());
  EXPECT_FALSE(run<Daemon>({}).rc.has_value());
}

}  // namespace
