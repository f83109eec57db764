// The control socket's protocol: handle_command, a table of requests with
// their exact responses and RtCommands, reload's answers, and what a broken
// request gets.
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "command_fixture.hpp"
#include "tank/config/fault_table.hpp"
#include "tank/control/control_mode.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/command_server.hpp"

namespace {

using namespace tank::daemon::command_test;

// ---------------------------------------------------------------------------
// handle_command

struct Case {
  const char* name;  // test name suffix
  Ctx ctx;
  std::string request;
  std::string response;  // exact
  std::string rt;        // describe_rt of the expected command; "none" for errors and status
};

std::ostream& operator<<(std::ostream& os, const Case& c) { return os << c.name << ": " << c.request; }

const std::string kKnown = "set_setpoint, set_mode, status, reload, inject_fault, clear_faults, acknowledge, experiment_start, experiment_abort";
// "a, b, c": the names a "must be one of" error lists, from their table.
template <typename Names>
std::string one_of(const Names& names) {
  std::string s;
  for (std::string_view n : names) s += (s.empty() ? "" : ", ") + std::string(n);
  return s;
}
std::vector<std::string_view> fault_type_names() {
  std::vector<std::string_view> v;
  for (const auto& t : tank::config::fault_types()) v.push_back(t.name);
  return v;
}
const std::string kFaultTypes = one_of(fault_type_names());
const std::string kModes = one_of(tank::control::kControlModeNames);
constexpr const char* kNoRt = "none";

const std::vector<Case>& cases() {
  static const std::vector<Case> list = {
      // set_setpoint
      {"setpoint_ok", Ctx::sim, R"({"cmd":"set_setpoint","value":0.35})",
       R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.35})", "set_setpoint 0.35"},
      {"setpoint_at_min", Ctx::sim, R"({"cmd":"set_setpoint","value":0.05})",
       R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.05})", "set_setpoint 0.05"},
      {"setpoint_at_max_key_order_free", Ctx::sim, R"( { "value" : 0.55 , "cmd" : "set_setpoint" } )",
       R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.55})", "set_setpoint 0.55"},
      {"setpoint_above_max", Ctx::sim, R"({"cmd":"set_setpoint","value":0.9})",
       err("value must be in [0.05, 0.55], got 0.9"), kNoRt},
      {"setpoint_below_min", Ctx::sim, R"({"cmd":"set_setpoint","value":0.049})",
       err("value must be in [0.05, 0.55], got 0.049"), kNoRt},
      {"setpoint_negative", Ctx::sim, R"({"cmd":"set_setpoint","value":-1})",
       err("value must be in [0.05, 0.55], got -1"), kNoRt},
      {"setpoint_huge", Ctx::sim, R"({"cmd":"set_setpoint","value":1e300})",
       err("value must be in [0.05, 0.55], got 1e+300"), kNoRt},
      {"setpoint_overflow", Ctx::sim, R"({"cmd":"set_setpoint","value":1e400})",
       err("invalid JSON: number overflow parsing '1e400'"), kNoRt},
      {"setpoint_nan_literal", Ctx::sim, R"({"cmd":"set_setpoint","value":NaN})",
       err("invalid JSON: parse error at line 1, column 31: syntax error while parsing value - invalid literal; "
           "last read: '\"value\":N'"),
       kNoRt},
      {"setpoint_string", Ctx::sim, R"({"cmd":"set_setpoint","value":"high"})",
       err(R"(value must be a number, got "high")"), kNoRt},
      {"setpoint_null", Ctx::sim, R"({"cmd":"set_setpoint","value":null})",
       err("value must be a number, got null"), kNoRt},
      {"setpoint_missing", Ctx::sim, R"({"cmd":"set_setpoint"})",
       err("value is required (a number in [0.05, 0.55])"), kNoRt},
      {"setpoint_typo_key", Ctx::sim, R"({"cmd":"set_setpoint","valeu":0.3})",
       err("value is required (a number in [0.05, 0.55]); valeu is not a known key (did you mean value?)"), kNoRt},
      {"setpoint_wrong_key", Ctx::sim, R"({"cmd":"set_setpoint","setpoint":0.3})",
       err("value is required (a number in [0.05, 0.55]); setpoint is not a known key (known here: cmd, value)"),
       kNoRt},
      {"setpoint_extra_key", Ctx::sim, R"({"cmd":"set_setpoint","value":0.3,"force":true})",
       err("force is not a known key (known here: cmd, value)"), kNoRt},
      {"setpoint_duplicate_key", Ctx::sim, R"({"cmd":"set_setpoint","value":0.3,"value":0.5})",
       err(R"(duplicate key "value")"), kNoRt},
      // set_mode
      {"mode_ftc", Ctx::sim, R"({"cmd":"set_mode","value":"ftc"})", R"({"ok":true,"cmd":"set_mode","mode":"ftc"})",
       "set_mode ftc"},
      {"mode_nominal", Ctx::socketcan, R"({"cmd":"set_mode","value":"nominal"})",
       R"({"ok":true,"cmd":"set_mode","mode":"nominal"})", "set_mode nominal"},
      {"mode_unknown", Ctx::sim, R"({"cmd":"set_mode","value":"turbo"})",
       err("value must be one of " + kModes + R"(, got "turbo")"), kNoRt},
      {"mode_not_string", Ctx::sim, R"({"cmd":"set_mode","value":1})",
       err("value must be one of " + kModes + ", got 1"), kNoRt},
      {"mode_missing", Ctx::sim, R"({"cmd":"set_mode"})", err("value is required (one of " + kModes + ")"), kNoRt},
      // status
      {"status", Ctx::sim, R"({"cmd":"status"})",
       R"({"ok":true,"cmd":"status","status":{"cycle":42,"state":"running"}})", kNoRt},
      {"status_extra_key", Ctx::sim, R"({"cmd":"status","verbose":true})",
       err("verbose is not a known key (known here: cmd)"), kNoRt},
      // inject_fault
      {"fault_leak", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"leak","start_s":10,"area_m2":1e-5}})",
       R"({"ok":true,"cmd":"inject_fault","fault":{"type":"leak","start_s":10.0,"end_s":null,"params":{"area_m2":1e-05}}})",
       "inject_fault leak start=10 end=inf alpha=1 area=1e-05 amplitude=0 period=0"},
      {"fault_loe_window", Ctx::sim,
       R"({"cmd":"inject_fault","fault":{"type":"loss_of_effectiveness","start_s":5,"end_s":20.5,"alpha":0.3,"name":"pump wear"}})",
       R"({"ok":true,"cmd":"inject_fault","fault":{"type":"loss_of_effectiveness","start_s":5.0,"end_s":20.5,"params":{"alpha":0.3}}})",
       "inject_fault loss_of_effectiveness start=5 end=20.5 alpha=0.3 area=0 amplitude=0 period=0"},
      {"fault_additive_periodic", Ctx::sim,
       R"({"cmd":"inject_fault","fault":{"type":"additive","amplitude_m3_s":-2e-5,"period_s":30}})",
       R"({"ok":true,"cmd":"inject_fault","fault":{"type":"additive","start_s":0.0,"end_s":null,"params":{"amplitude_m3_s":-2e-05,"period_s":30.0}}})",
       "inject_fault additive start=0 end=inf alpha=1 area=0 amplitude=-2e-05 period=30"},
      {"fault_sensor_nan", Ctx::hooks, R"({"cmd":"inject_fault","fault":{"type":"sensor_nan","start_s":1,"end_s":2}})",
       R"({"ok":true,"cmd":"inject_fault","fault":{"type":"sensor_nan","start_s":1.0,"end_s":2.0,"params":{}}})",
       "inject_fault sensor_nan start=1 end=2 alpha=1 area=0 amplitude=0 period=0"},
      {"fault_problems_joined", Ctx::sim,
       R"({"cmd":"inject_fault","fault":{"type":"leak","start_s":-2,"area_m2":-1}})",
       err("fault.start_s must be >= 0, got -2; fault.area_m2 must be > 0, got -1"), kNoRt},
      {"fault_end_before_start", Ctx::sim,
       R"({"cmd":"inject_fault","fault":{"type":"sensor_silence","start_s":5,"end_s":5}})",
       err("fault.end_s must be > start_s (5), got 5"), kNoRt},
      {"fault_unknown_type", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"flood"}})",
       err("fault.type must be one of " + kFaultTypes + R"(, got "flood")"), kNoRt},
      {"fault_missing_parameter", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"loss_of_effectiveness"}})",
       err("fault.alpha is required (a number in (0, 1])"), kNoRt},
      {"fault_typo_key", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"leak","area_m2":1e-5,"strat_s":3}})",
       err("fault.strat_s is not a known key (did you mean start_s?)"), kNoRt},
      {"fault_not_object", Ctx::sim, R"({"cmd":"inject_fault","fault":[1]})",
       err("fault must be an object, got an array"), kNoRt},
      {"fault_missing", Ctx::sim, R"({"cmd":"inject_fault"})", err("fault is required (a fault object)"), kNoRt},
      {"fault_extra_key", Ctx::sim, R"({"cmd":"inject_fault","fault":{"type":"sensor_nan"},"faults":[]})",
       err("faults is not a known key (did you mean fault?)"), kNoRt},
      {"fault_needs_sim", Ctx::socketcan, R"({"cmd":"inject_fault","fault":{"type":"sensor_nan"}})",
       err("inject_fault needs the sim driver (driver.type is socketcan)"), kNoRt},
      // clear_faults
      {"clear_faults", Ctx::sim, R"({"cmd":"clear_faults"})", R"({"ok":true,"cmd":"clear_faults"})", "clear_faults"},
      {"clear_faults_needs_sim", Ctx::socketcan, R"({"cmd":"clear_faults"})",
       err("clear_faults needs the sim driver (driver.type is socketcan)"), kNoRt},
      // acknowledge: on every driver (a latched state is the rig's as much as the sim's)
      {"acknowledge", Ctx::socketcan, R"({"cmd":"acknowledge"})", R"({"ok":true,"cmd":"acknowledge"})",
       "acknowledge"},
      {"acknowledge_takes_no_arguments", Ctx::sim, R"({"cmd":"acknowledge","state":"sensor_jump"})",
       err("state is not a known key (known here: cmd)"), kNoRt},
      // stall_loop
      {"stall_ok", Ctx::hooks, R"({"cmd":"stall_loop","seconds":1.5})",
       R"({"ok":true,"cmd":"stall_loop","seconds":1.5})", "stall_loop 1500000000"},
      {"stall_at_max", Ctx::hooks, R"({"cmd":"stall_loop","seconds":60})",
       R"({"ok":true,"cmd":"stall_loop","seconds":60.0})", "stall_loop 60000000000"},
      {"stall_zero", Ctx::hooks, R"({"cmd":"stall_loop","seconds":0})", err("seconds must be in (0, 60], got 0"),
       kNoRt},
      {"stall_too_long", Ctx::hooks, R"({"cmd":"stall_loop","seconds":61})",
       err("seconds must be in (0, 60], got 61"), kNoRt},
      {"stall_missing", Ctx::hooks, R"({"cmd":"stall_loop"})", err("seconds is required (a number in (0, 60])"),
       kNoRt},
      {"stall_without_hooks", Ctx::sim, R"({"cmd":"stall_loop","seconds":1})",
       err("stall_loop is a test hook: it needs loop.test_hooks = true"), kNoRt},
      // the request itself
      {"garbage", Ctx::sim, "garbage",
       err("invalid JSON: parse error at line 1, column 1: syntax error while parsing value - invalid literal; "
           "last read: 'g'"),
       kNoRt},
      {"empty", Ctx::sim, "",
       err("invalid JSON: parse error at line 1, column 1: syntax error while parsing value - unexpected end of "
           "input; expected '[', '{', or a literal"),
       kNoRt},
      {"truncated", Ctx::sim, R"({"cmd":"status")",
       err("invalid JSON: parse error at line 1, column 16: syntax error while parsing object - unexpected end of "
           "input; expected '}'"),
       kNoRt},
      {"trailing_garbage", Ctx::sim, R"({"cmd":"status"} x)",
       err("invalid JSON: parse error at line 1, column 18: syntax error while parsing value - invalid literal; "
           "last read: '\"status\"} x'; expected end of input"),
       kNoRt},
      {"array", Ctx::sim, R"(["cmd","status"])", err("request must be a JSON object, got an array"), kNoRt},
      {"string", Ctx::sim, R"("status")", err(R"(request must be a JSON object, got "status")"), kNoRt},
      {"number", Ctx::sim, "42", err("request must be a JSON object, got 42"), kNoRt},
      {"cmd_missing", Ctx::sim, "{}", err("cmd is required (one of " + kKnown + ")"), kNoRt},
      {"cmd_missing_hooks_lists_stall", Ctx::hooks, R"({"value":0.3})",
       err("cmd is required (one of " + kKnown + ", stall_loop)"), kNoRt},
      {"cmd_not_string", Ctx::sim, R"({"cmd":5})", err("cmd must be a string, got 5"), kNoRt},
      {"cmd_unknown", Ctx::sim, R"({"cmd":"foo"})", err(R"(unknown command "foo" (known: )" + kKnown + ")"), kNoRt},
      {"cmd_case_matters", Ctx::sim, R"({"cmd":"STATUS"})",
       err(R"(unknown command "STATUS" (known: )" + kKnown + ")"), kNoRt},
  };
  return list;
}

class CommandHandlerTable : public testing::TestWithParam<Case> {};

TEST_P(CommandHandlerTable, ExactResponseAndRtCommand) {
  const Case& c = GetParam();
  const CommandResult r = handle_command(c.request, context(c.ctx));
  EXPECT_EQ(r.response, c.response);
  EXPECT_EQ(describe_rt(r.rt), c.rt);
  const bool expect_ok = c.response.starts_with(R"({"ok":true)");
  EXPECT_EQ(r.ok, expect_ok);
  if (!expect_ok) {
    EXPECT_FALSE(r.rt.has_value()) << "an error must change nothing";
  }
  // Every response is one JSON object on one line.
  EXPECT_EQ(r.response.find('\n'), std::string::npos);
  EXPECT_TRUE(nlohmann::json::parse(r.response).is_object());
}

INSTANTIATE_TEST_SUITE_P(Command, CommandHandlerTable, testing::ValuesIn(cases()),
                         [](const testing::TestParamInfo<Case>& p) { return std::string(p.param.name); });

TEST(CommandHandler, TableCoversAtLeast25Requests) { EXPECT_GE(cases().size(), 25U); }

TEST(CommandHandler, StatusCallbackThrowingIsAnErrorResponse) {
  CommandContext ctx = context(Ctx::sim);
  ctx.status = []() -> nlohmann::json { throw std::runtime_error("telemetry not ready"); };
  const CommandResult r = handle_command(R"({"cmd":"status"})", ctx);
  EXPECT_EQ(r.response, err("internal error: telemetry not ready"));
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.rt);
}

TEST(CommandHandler, ReloadAnswersWhatChangedAndWhatNeedsARestart) {
  CommandContext ctx = context(Ctx::sim);
  int calls = 0;
  ctx.reload = [&calls] {
    ++calls;
    tank::daemon::ReloadResult r;
    r.config_path = "/etc/tankd/tankd.json";
    r.changes = {{"control.setpoint_m", "0.4", "0.45", true},
                 {"control.mode", R"("ftc")", R"("nominal")", true},
                 {"loop.period_ms", "10", "5", false}};
    return r;
  };
  const CommandResult r = handle_command(R"({"cmd":"reload"})", ctx);
  EXPECT_EQ(calls, 1);
  EXPECT_TRUE(r.ok);
  EXPECT_FALSE(r.rt) << "the daemon's reload queues its own set_params";
  EXPECT_EQ(r.response,
            R"({"ok":true,"cmd":"reload","config":"/etc/tankd/tankd.json","applied":[)"
            R"({"key":"control.setpoint_m","old":0.4,"new":0.45},{"key":"control.mode","old":"ftc","new":"nominal"}],)"
            R"("restart_required":[{"key":"loop.period_ms","old":10,"new":5}]})");
}

TEST(CommandHandler, ReloadOfAnUnchangedFileAnswersEmptyLists) {
  CommandContext ctx = context(Ctx::socketcan);
  ctx.reload = [] { return tank::daemon::ReloadResult{"/c.json", {}, {}}; };
  EXPECT_EQ(handle_command(R"({"cmd":"reload"})", ctx).response,
            R"({"ok":true,"cmd":"reload","config":"/c.json","applied":[],"restart_required":[]})");
}

TEST(CommandHandler, ReloadRejectedNamesEveryProblem) {
  CommandContext ctx = context(Ctx::sim);
  ctx.reload = [] {
    tank::daemon::ReloadResult r;
    r.config_path = "/c.json";
    r.problems = {"control.setpoint_m must be a number, got \"high\"", "loop.period_ms must be in [1, 100], got 0"};
    return r;
  };
  const CommandResult r = handle_command(R"({"cmd":"reload"})", ctx);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.rt);
  EXPECT_EQ(r.response,
            R"({"ok":false,"error":"reload rejected: control.setpoint_m must be a number, got \"high\"; )"
            R"(loop.period_ms must be in [1, 100], got 0","config":"/c.json","problems":[)"
            R"("control.setpoint_m must be a number, got \"high\"","loop.period_ms must be in [1, 100], got 0"]})");
}

TEST(CommandHandler, ReloadTakesNoArgumentsAndNeedsTheDaemon) {
  CommandContext ctx = context(Ctx::sim);
  int calls = 0;
  ctx.reload = [&calls] {
    ++calls;
    return tank::daemon::ReloadResult{};
  };
  EXPECT_EQ(handle_command(R"({"cmd":"reload","file":"/tmp/x.json"})", ctx).response,
            err("file is not a known key (known here: cmd)"));
  EXPECT_EQ(calls, 0) << "a bad request must not reload";
  ctx.reload = nullptr;
  EXPECT_EQ(handle_command(R"({"cmd":"reload"})", ctx).response, err("reload is not available"));
}

TEST(CommandHandler, WithoutConfigIsAnErrorResponse) {
  CommandContext ctx = context(Ctx::sim);
  ctx.config = nullptr;
  const CommandResult r = handle_command(R"({"cmd":"set_setpoint","value":0.3})", ctx);
  EXPECT_EQ(r.response, err("internal error: no configuration"));
  EXPECT_FALSE(r.rt);
}

TEST(CommandHandler, SetpointLimitsComeFromTheConfig) {
  Config cfg{};
  cfg.commands.setpoint_min_m = 0.1;
  cfg.commands.setpoint_max_m = 0.2;
  CommandContext ctx = context(Ctx::sim);
  ctx.config = &cfg;
  EXPECT_EQ(handle_command(R"({"cmd":"set_setpoint","value":0.35})", ctx).response,
            err("value must be in [0.1, 0.2], got 0.35"));
  EXPECT_EQ(describe_rt(handle_command(R"({"cmd":"set_setpoint","value":0.15})", ctx).rt), "set_setpoint 0.15");
}

TEST(CommandHandler, InvalidUtf8NeverBreaksTheResponse) {
  // The parser rejects it; the echoed token must still give valid JSON.
  const CommandResult r = handle_command("{\"cmd\":\"\xff\xfe\"}", context(Ctx::sim));
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.response.starts_with(R"({"ok":false,"error":"invalid JSON: )")) << r.response;
  EXPECT_TRUE(nlohmann::json::parse(r.response).is_object());
}

TEST(CommandHandler, LongUnknownCommandIsTruncatedInTheMessage) {
  const std::string name(500, 'a');
  const CommandResult r = handle_command(R"({"cmd":")" + name + "\"}", context(Ctx::sim));
  EXPECT_FALSE(r.ok);
  EXPECT_LT(r.response.size(), 300U);
  EXPECT_TRUE(r.response.starts_with(R"({"ok":false,"error":"unknown command \"aaaa)")) << r.response;
}

}  // namespace
