// The key and fault tables (tank/config/keys.hpp, fault_table.hpp): they are
// consistent in themselves, the reader reads exactly the keys they list with
// the ranges they give, and changed_keys reports what a reload changes and
// whether it applies without a restart.
#include <algorithm>
#include <cmath>
#include <set>
#include <iterator>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tank/config/config.hpp"
#include "tank/control/control_mode.hpp"
#include "tank/config/fault_table.hpp"
#include "tank/config/json_reader.hpp"
#include "tank/config/keys.hpp"

namespace {

namespace cfg = tank::config;
using cfg::Config;
using cfg::ConfigError;
using cfg::KeySpec;
using cfg::KeyType;
using testing::Contains;
using testing::ElementsAre;
using testing::IsEmpty;

std::vector<std::string> problems_of_config(const std::string& text) {
  try {
    (void)cfg::parse_config(text, "tankd.json");
  } catch (const ConfigError& e) {
    return e.problems();
  }
  return {};
}

std::vector<std::string> problems_of_scenario(const std::string& text) {
  try {
    (void)cfg::parse_run("{}", "tankd.json", text, "s.json");
  } catch (const ConfigError& e) {
    return e.problems();
  }
  return {};
}

// {"a": {"b": {"c": value}}} for the path "a.b.c".
cfg::Json document_with(std::string_view path, cfg::Json value) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    parts.emplace_back(path.substr(start, dot - start));
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  cfg::Json doc = std::move(value);
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) doc = cfg::Json{{*it, std::move(doc)}};
  return doc;
}

// ---------------------------------------------------------------------------
// The table in itself.

TEST(KeyTable, PathsAreUniqueAndEverySectionIsDeclared) {
  std::set<std::string_view> paths;
  std::set<std::string_view> sections;
  for (const auto& s : cfg::config_sections()) sections.insert(s.path);
  for (const KeySpec& k : cfg::config_keys()) {
    SCOPED_TRACE(std::string(k.path));
    EXPECT_TRUE(paths.insert(k.path).second) << "duplicate row";
    EXPECT_TRUE(sections.count(k.section())) << "section not in config_sections()";
    EXPECT_FALSE(k.meaning.empty());
  }
}

TEST(KeyTable, KeysOfASectionAreContiguousAndInSectionOrder) {
  std::vector<std::string_view> order;
  for (const KeySpec& k : cfg::config_keys()) {
    if (order.empty() || order.back() != k.section()) order.push_back(k.section());
  }
  std::vector<std::string_view> declared;
  for (const auto& s : cfg::config_sections()) declared.push_back(s.path);
  EXPECT_EQ(order, declared);
}

TEST(KeyTable, EachRowDescribesItsType) {
  for (const KeySpec& k : cfg::config_keys()) {
    SCOPED_TRACE(std::string(k.path));
    switch (k.type()) {
      case KeyType::number:
        EXPECT_TRUE(k.range.contains(default_value(k).get<double>())) << "default outside the range";
        break;
      case KeyType::integer: {
        EXPECT_LT(k.int_min, k.int_max);
        const auto d = default_value(k).get<long long>();
        EXPECT_TRUE(d >= k.int_min && d <= k.int_max) << "default outside the bounds";
        break;
      }
      case KeyType::choice: EXPECT_GE(k.choices.size(), 2U); break;
      case KeyType::string:
        if (k.max_length > 0) {
          EXPECT_FALSE(k.length_what.empty());
        }
        break;
      case KeyType::optional_number:
      case KeyType::optional_coeffs3:
        EXPECT_TRUE(default_value(k).is_null()) << "an optional key is absent by default";
        EXPECT_FALSE(k.absent_means.empty()) << "an optional key says what its absence means";
        break;
      case KeyType::unsigned64:
      case KeyType::boolean:
      case KeyType::id_list:
      case KeyType::optional_id_list:
      case KeyType::coeffs3: break;
    }
  }
}

TEST(KeyTable, ChoicesAreInTheEnumsOrder) {
  const KeySpec* mode = cfg::find_key("control.mode");
  ASSERT_NE(mode, nullptr);
  ASSERT_EQ(mode->choices.size(), std::size(tank::control::kControlModes));
  for (const auto& m : tank::control::kControlModes) {
    EXPECT_EQ(mode->choices[static_cast<std::size_t>(m.value)], tank::control::to_string(m.value));
    // Its meaning names each law with what its row says of it.
    EXPECT_NE(mode->meaning.find(std::string(m.name) + " (" + std::string(m.meaning) + ")"), std::string_view::npos)
        << m.name;
  }
  const KeySpec* driver = cfg::find_key("driver.type");
  ASSERT_NE(driver, nullptr);
  EXPECT_EQ(driver->choices[static_cast<std::size_t>(cfg::DriverType::sim)], "sim");
  EXPECT_EQ(driver->choices[static_cast<std::size_t>(cfg::DriverType::socketcan)], "socketcan");
}

TEST(KeyTable, DefaultsComeFromTheStructInitialisers) {
  const Config c{};
  EXPECT_EQ(cfg::default_value(*cfg::find_key("model.tank_area_m2")), c.model.tank.tank_area_m2);
  EXPECT_EQ(cfg::default_value(*cfg::find_key("control.mode")), "active_ftc");
  EXPECT_EQ(cfg::default_value(*cfg::find_key("driver.socketcan.level_sensor_id")), 0x110);
  EXPECT_EQ(cfg::default_value(*cfg::find_key("control.allowed_uids")), cfg::Json::array({0}));
  EXPECT_TRUE(cfg::default_value(*cfg::find_key("control.allowed_gids")).is_null());
  EXPECT_EQ(cfg::default_value(*cfg::find_key("model.inlet_gain_coeffs")), cfg::Json::array({0.68, -0.6614, 0.7857}));
  EXPECT_EQ(cfg::find_key("no.such_key"), nullptr);
}

TEST(KeyTable, RulesNameKeysOfTheTable) {
  for (const auto& rule : cfg::config_rules()) {
    SCOPED_TRACE(std::string(rule.text));
    EXPECT_FALSE(rule.keys.empty());
    EXPECT_FALSE(rule.why.empty());
    EXPECT_NE(rule.check, nullptr);
    for (auto key : rule.keys) EXPECT_NE(cfg::find_key(key), nullptr) << key;
    if (!rule.section.empty()) {
      const auto& sections = cfg::config_sections();
      EXPECT_TRUE(std::any_of(sections.begin(), sections.end(), [&](const auto& s) { return s.path == rule.section; }));
    }
  }
}

// ---------------------------------------------------------------------------
// The reader reads what the table says.

// A misspelt key far from every real one lists the keys the reader knows there.
TEST(TableDrivenReader, KnowsExactlyTheTablesKeysInEverySection) {
  for (const auto& section : cfg::config_sections()) {
    SCOPED_TRACE(std::string(section.path));
    std::vector<std::string> known;
    for (const KeySpec& k : cfg::config_keys()) {
      if (k.section() == section.path) known.emplace_back(k.name());
    }
    for (const auto& child : cfg::config_sections()) {
      if (child.parent() == section.path) known.emplace_back(child.name());
    }
    std::sort(known.begin(), known.end());
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    const auto doc = document_with(std::string(section.path) + ".qqqqqqqqqqqq", 1);
    EXPECT_THAT(problems_of_config(doc.dump()),
                ElementsAre(std::string(section.path) + ".qqqqqqqqqqqq is not a known key (known here: " + list + ")"));
  }
}

TEST(TableDrivenReader, RejectsEveryNumberJustOutsideItsRangeWithTheRangeInTheMessage) {
  for (const KeySpec& k : cfg::config_keys()) {
    if (k.type() != KeyType::number) continue;
    SCOPED_TRACE(std::string(k.path));
    std::vector<double> outside;
    if (std::isfinite(k.range.lo)) outside.push_back(k.range.lo_open ? k.range.lo : k.range.lo - 0.5);
    if (std::isfinite(k.range.hi)) outside.push_back(k.range.hi_open ? k.range.hi : k.range.hi + 0.5);
    ASSERT_FALSE(outside.empty()) << "a number key without any bound";
    for (double v : outside) {
      EXPECT_THAT(
          problems_of_config(document_with(k.path, v).dump()),
          Contains(std::string(k.path) + " must be " + k.range.text() + ", got " + cfg::describe(cfg::Json(v))));
    }
  }
}

TEST(TableDrivenReader, RejectsEveryIntegerJustOutsideItsBounds) {
  for (const KeySpec& k : cfg::config_keys()) {
    if (k.type() != KeyType::integer) continue;
    SCOPED_TRACE(std::string(k.path));
    const std::string bounds = "[" + std::to_string(k.int_min) + ", " + std::to_string(k.int_max) + "]";
    for (long long v : {k.int_min - 1, k.int_max + 1}) {
      EXPECT_THAT(problems_of_config(document_with(k.path, v).dump()),
                  Contains(std::string(k.path) + " must be in " + bounds + ", got " + std::to_string(v)));
    }
  }
}

TEST(TableDrivenReader, ReadsEveryKeyIntoTheFieldTheTableNames) {
  // A document that sets every key to a valid value other than its default
  // (keeping the rules that span keys) reads back as those values.
  const cfg::Json values = {
      {"model.tank_area_m2", 0.02},
      {"model.outlet_area_m2", 1e-5},
      {"model.inlet_gain_coeffs", {0.5, 0.0, 0.1}},
      {"model.gravity_m_s2", 9.8},
      {"model.delay_s", 1.5},
      {"control.mode", "nominal"},
      {"control.setpoint_m", 0.3},
      {"control.gain_k", 0.3},
      {"control.gamma_gain", 2.0},
      {"control.pump_max_m3_s", 3e-4},
      {"control.mode_blend_s", 2.0},
      {"control.socket", "/tmp/c.sock"},
      {"control.setpoint_min_m", 0.1},
      {"control.setpoint_max_m", 0.5},
      {"control.allowed_uids", cfg::Json::array({0, 1000})},
      {"control.allowed_gids", cfg::Json::array({100})},
      {"control.input_delay_s", 1.5},
      {"control.active.gain_k", 0.4},
      {"control.active.observer_bandwidth_rad_s", 2.0},
      {"control.active.filter_s", 1.0},
      {"control.active.detect_threshold_m_s", 5e-4},
      {"control.active.detect_hold_s", 0.5},
      {"control.active.sensor_noise_m", 2e-4},
      {"loop.period_ms", 5.0},
      {"loop.rt_priority", 50},
      {"loop.cpu", 1},
      {"loop.lock_memory", false},
      {"loop.test_hooks", true},
      {"experiment.allow_fault_emulation", true},
      {"safety.level_high_high_m", 0.7},
      {"safety.sensor_timeout_ms", 200.0},
      {"safety.recovery_samples", 5},
      {"driver.type", "socketcan"},
      {"driver.socketcan.interface", "vcan0"},
      {"driver.socketcan.level_sensor_id", 0x120},
      {"driver.socketcan.pump_command_id", 0x220},
      {"driver.socketcan.pump_status_id", 0x221},
      {"driver.socketcan.rcvbuf_bytes", 8192},
      {"driver.socketcan.sndbuf_bytes", 8192},
      {"driver.socketcan.reattach_interval_ms", 250.0},
      {"driver.socketcan.bitrate_bps", 250000},
      {"driver.socketcan.max_rx_per_cycle", 40},
      {"driver.socketcan.babble_rate_factor", 6.0},
      {"driver.socketcan.pump_status", "required"},
      {"driver.socketcan.babble_bound_cycles", 5},
      {"telemetry.socket", "/tmp/t.sock"},
      {"telemetry.rate_hz", 50.0},
      {"telemetry.max_clients", 8},
      {"telemetry.client_buffer_bytes", 8192},
      {"telemetry.max_clients_per_uid", 3},
      {"telemetry.reserved_clients", 2},
      {"plant.sensor_rate_hz", 50.0},
      {"plant.pump_timeout_ms", 300.0},
      {"plant.pump_reports_flow", false},
      {"sim.x0_m", 0.1},
      {"sim.input_delay_s", 0.5},
      {"sim.sensor_noise_m", 0.001},
      {"sim.flow_noise_m3_s", 1e-6},
      {"sim.seed", 7},
      {"sim.step_s", 0.002},
      {"sim.scenario", "s.json"},
      {"sim.plant_model.tank_area_m2", 0.017},
      {"sim.plant_model.outlet_area_m2", 2.2e-5},
      {"sim.plant_model.inlet_gain_coeffs", {0.6, -0.5, 0.7}},
      {"sim.plant_model.gravity_m_s2", 9.7},
      {"sim.plant_model.delay_s", 2.2},
      {"monitor.listen", "[::1]:9100"},
      {"monitor.events_hz", 5.0},
      {"monitor.max_clients", 4},
      {"monitor.window_s", 60.0},
      {"monitor.max_connections", 64},
      {"monitor.idle_timeout_s", 3.0},
      {"monitor.max_connections_per_ip", 12},
      {"monitor.header_timeout_s", 4.0},
      {"monitor.user", "monitor-test"},
      {"diagnosis.sensor_noise_m", 0.002},
      {"diagnosis.sensor_resolution_m", 1e-5},
      {"diagnosis.flow_noise_m3_s", 2e-6},
      {"diagnosis.on_pump_fault", "stop"},
      {"diagnosis.on_leak", "stop"},
      {"diagnosis.twin_margin_m", 0.1},
  };
  cfg::Json doc = cfg::Json::object();
  for (const KeySpec& k : cfg::config_keys()) {
    SCOPED_TRACE(std::string(k.path));
    ASSERT_TRUE(values.contains(std::string(k.path))) << "the test has no value for this key";
    ASSERT_NE(values[std::string(k.path)], cfg::default_value(k)) << "the test's value is the default";
    doc.merge_patch(document_with(k.path, values[std::string(k.path)]));
  }
  EXPECT_EQ(values.size(), cfg::config_keys().size());
  const Config c = cfg::parse_config(doc.dump());
  for (const KeySpec& k : cfg::config_keys()) {
    EXPECT_EQ(cfg::key_value(k, c), values[std::string(k.path)]) << k.path;
  }
  // Everything differs from the defaults, key by key.
  EXPECT_EQ(cfg::changed_keys(Config{}, c).size(), cfg::config_keys().size());
  // And the document of those values reads back to them, every key set.
  const Config back = cfg::parse_config(cfg::config_document(c).dump());
  EXPECT_THAT(cfg::changed_keys(c, back), IsEmpty());
}

// What tankd reports as its configuration (an experiment run's copy): a
// document parse_config reads back to the same values, also for a reload's
// mix of two files, and with absent optional keys left out rather than null.
TEST(ConfigDocument, ReadsBackToTheSameValuesForDefaultsAndAReloadsMix) {
  const Config defaults{};
  const nlohmann::ordered_json doc = cfg::config_document(defaults);
  EXPECT_FALSE(doc["control"].contains("allowed_gids")) << "an absent optional key stays absent";
  EXPECT_EQ(doc["control"]["setpoint_m"], 0.4);
  EXPECT_EQ(doc["driver"]["socketcan"]["interface"], defaults.driver.socketcan.interface);
  EXPECT_THAT(cfg::changed_keys(defaults, cfg::parse_config(doc.dump())), IsEmpty());

  Config file;
  file.control.setpoint_m = 0.3;
  file.control.mode = tank::control::ControlMode::nominal;
  file.control.input_delay_s = 0.5;  // restart-only: the mix keeps the running 0
  const Config mix = cfg::with_reloadable(Config{}, file);
  const Config back = cfg::parse_config(cfg::config_document(mix).dump(2));
  EXPECT_THAT(cfg::changed_keys(mix, back), IsEmpty());
  EXPECT_EQ(back.control.setpoint_m, 0.3);
  EXPECT_EQ(back.control.input_delay_s, 0.0);
}

// ---------------------------------------------------------------------------
// Fault tables.

TEST(FaultTable, RowsAreInEnumOrderAndNameTheTypes) {
  ASSERT_EQ(cfg::fault_types().size(), cfg::kFaultTypeCount);
  for (std::size_t i = 0; i < cfg::kFaultTypeCount; ++i) {
    const auto t = static_cast<cfg::FaultType>(i);
    EXPECT_EQ(cfg::fault_types()[i].type, t);
    EXPECT_EQ(cfg::fault_types()[i].name, cfg::to_string(t));
    EXPECT_EQ(&cfg::fault_info(t), &cfg::fault_types()[i]);
    EXPECT_FALSE(cfg::fault_types()[i].effect.empty());
  }
  ASSERT_EQ(cfg::bus_fault_types().size(), cfg::kBusFaultTypeCount);
  for (std::size_t i = 0; i < cfg::kBusFaultTypeCount; ++i) {
    const auto t = static_cast<cfg::BusFaultType>(i);
    EXPECT_EQ(cfg::bus_fault_types()[i].type, t);
    EXPECT_EQ(cfg::bus_fault_types()[i].name, cfg::to_string(t));
    EXPECT_FALSE(cfg::bus_fault_types()[i].effect.empty());
  }
}

TEST(FaultTable, TheReaderKnowsEachTypesParametersAndTheWindowKeys) {
  for (const auto& kind : cfg::fault_types()) {
    SCOPED_TRACE(std::string(kind.name));
    std::vector<std::string> known{"end_s", "name", "start_s", "type"};
    cfg::Json fault = {{"type", kind.name}, {"qqqqqqqqqqqq", 1}};
    for (const auto& p : kind.params) {
      known.emplace_back(p.key);
      fault[std::string(p.key)] = p.range.hi;  // in range for every parameter that has a finite top
      if (!std::isfinite(p.range.hi)) fault[std::string(p.key)] = 1.0;
    }
    std::sort(known.begin(), known.end());
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    const cfg::Json scenario = {{"duration_s", 10}, {"faults", {fault}}};
    EXPECT_THAT(problems_of_scenario(scenario.dump()),
                ElementsAre("faults[0].qqqqqqqqqqqq is not a known key (known here: " + list + ")"));
  }
}

TEST(FaultTable, EveryRequiredParameterIsRequiredWithItsRange) {
  for (const auto& kind : cfg::fault_types()) {
    for (const auto& p : kind.params) {
      if (!p.required) continue;
      const cfg::Json scenario = {{"duration_s", 10}, {"faults", {{{"type", kind.name}}}}};
      EXPECT_THAT(problems_of_scenario(scenario.dump()),
                  Contains("faults[0]." + std::string(p.key) + " is required (a number " + p.range.text() + ")"));
    }
  }
  for (const auto& kind : cfg::bus_fault_types()) {
    for (const auto& p : kind.params) {
      if (!p.required) continue;
      const cfg::Json scenario = {{"duration_s", 10}, {"bus_faults", {{{"type", kind.name}}}}};
      EXPECT_THAT(problems_of_scenario(scenario.dump()),
                  Contains("bus_faults[0]." + std::string(p.key) + " is required (a number " + p.range.text() + ")"));
    }
  }
}

TEST(FaultTable, ParametersGoIntoTheFieldsTheRowsName) {
  for (const auto& kind : cfg::fault_types()) {
    SCOPED_TRACE(std::string(kind.name));
    cfg::Json fault = {{"type", kind.name}};
    double v = 0.25;
    for (const auto& p : kind.params) fault[std::string(p.key)] = v += 0.125;
    const cfg::FaultSpec f = cfg::parse_fault(fault.dump());
    EXPECT_EQ(f.type, kind.type);
    v = 0.25;
    for (const auto& p : kind.params) EXPECT_DOUBLE_EQ(f.*p.field, v += 0.125) << p.key;
  }
}

TEST(ScenarioKeys, EveryRoleHasARowAndTheReaderKnowsExactlyThose) {
  std::vector<std::string> known;
  for (const auto& k : cfg::scenario_keys()) {
    known.emplace_back(k.key);
    EXPECT_EQ(cfg::scenario_key(k.role).key, k.key);
  }
  std::sort(known.begin(), known.end());
  std::string list;
  for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
  EXPECT_THAT(problems_of_scenario(R"({"duration_s": 10, "qqqqqqqqqqqq": 1})"),
              ElementsAre("qqqqqqqqqqqq is not a known key (known here: " + list + ")"));
}

// ---------------------------------------------------------------------------
// changed_keys: what a reload changes.

TEST(ChangedKeys, NoneBetweenEqualConfigs) { EXPECT_THAT(cfg::changed_keys(Config{}, Config{}), IsEmpty()); }

TEST(ChangedKeys, NamesTheKeyWithBothValuesAsJsonAndWhetherAReloadAppliesIt) {
  Config next{};
  next.control.setpoint_m = 0.3;
  next.loop.period_ms = 20.0;
  next.control.mode = tank::control::ControlMode::nominal;
  next.commands.allowed_gids = std::vector<std::uint32_t>{100, 101};
  next.driver.socketcan.interface = "vcan0";
  const auto changes = cfg::changed_keys(Config{}, next);
  ASSERT_EQ(changes.size(), 5U);
  // In table order.
  EXPECT_EQ(changes[0].key, "control.mode");
  EXPECT_EQ(changes[0].old_value, R"("active_ftc")");
  EXPECT_EQ(changes[0].new_value, R"("nominal")");
  EXPECT_TRUE(changes[0].reloadable);
  EXPECT_EQ(changes[1].key, "control.setpoint_m");
  EXPECT_EQ(changes[1].old_value, "0.4");
  EXPECT_EQ(changes[1].new_value, "0.3");
  EXPECT_TRUE(changes[1].reloadable);
  EXPECT_EQ(changes[2].key, "control.allowed_gids");
  EXPECT_EQ(changes[2].old_value, "null");
  EXPECT_EQ(changes[2].new_value, "[100,101]");
  EXPECT_FALSE(changes[2].reloadable);
  EXPECT_EQ(changes[3].key, "loop.period_ms");
  EXPECT_EQ(changes[3].old_value, "10.0");
  EXPECT_EQ(changes[3].new_value, "20.0");
  EXPECT_FALSE(changes[3].reloadable);
  EXPECT_EQ(changes[4].key, "driver.socketcan.interface");
  EXPECT_EQ(changes[4].old_value, R"("can0")");
  EXPECT_EQ(changes[4].new_value, R"("vcan0")");
  EXPECT_FALSE(changes[4].reloadable);
}

TEST(ChangedKeys, ComparesParsedConfigs) {
  const Config before = cfg::parse_config(R"({"safety": {"recovery_samples": 10}, "sim": {"seed": 1}})");
  const Config after =
      cfg::parse_config(R"({"safety": {"recovery_samples": 20}, "sim": {"seed": 18446744073709551615}})");
  const auto changes = cfg::changed_keys(before, after);
  ASSERT_EQ(changes.size(), 2U);
  EXPECT_EQ(changes[0].key, "safety.recovery_samples");
  EXPECT_EQ(changes[0].new_value, "20");
  EXPECT_TRUE(changes[0].reloadable);
  EXPECT_EQ(changes[1].key, "sim.seed");
  EXPECT_EQ(changes[1].new_value, "18446744073709551615");
  EXPECT_FALSE(changes[1].reloadable);
}

// SIGHUP applies the law's parameters, the setpoint limits and all of
// safety.* (daemon/tankd/src/reload.cpp); everything else needs a restart.
TEST(ChangedKeys, ReloadableKeysAreWhatTheDaemonAppliesOnSighup) {
  std::vector<std::string> reloadable;
  for (const KeySpec& k : cfg::config_keys()) {
    if (k.reloadable) reloadable.emplace_back(k.path);
  }
  EXPECT_THAT(reloadable, ElementsAre("control.mode", "control.setpoint_m", "control.gain_k", "control.gamma_gain",
                                      "control.pump_max_m3_s", "control.mode_blend_s", "control.setpoint_min_m",
                                      "control.setpoint_max_m", "control.active.gain_k",
                                      "control.active.observer_bandwidth_rad_s", "control.active.filter_s",
                                      "control.active.detect_threshold_m_s", "control.active.detect_hold_s",
                                      "control.active.sensor_noise_m", "safety.level_high_high_m",
                                      "safety.sensor_timeout_ms", "safety.recovery_samples"));
}

// A reload runs the running restart-only keys with the file's reloadable ones.
TEST(Reload, WithReloadableTakesTheReloadableKeysAndKeepsTheRest) {
  Config running;
  Config file;
  file.control.setpoint_m = 0.3;          // reloadable
  file.safety.sensor_timeout_ms = 250.0;  // reloadable
  file.control.input_delay_s = 0.5;       // restart-only
  file.loop.period_ms = 5.0;              // restart-only
  const Config applied = cfg::with_reloadable(running, file);
  EXPECT_EQ(applied.control.setpoint_m, 0.3);
  EXPECT_EQ(applied.safety.sensor_timeout_ms, 250.0);
  EXPECT_EQ(applied.control.input_delay_s, 0.0);
  EXPECT_EQ(applied.loop.period_ms, 10.0);
  for (const cfg::KeyChange& c : cfg::changed_keys(running, applied)) {
    EXPECT_TRUE(c.reloadable) << c.key << " is restart-only, yet it changed";
  }
  EXPECT_THAT(cfg::rule_problems(applied), IsEmpty());
}

TEST(Reload, RuleProblemsJudgesTheMixAsParseConfigWould) {
  Config running;  // loop.period_ms 10
  Config file;
  file.loop.period_ms = 5.0;
  file.safety.sensor_timeout_ms = 5.0;  // fine with the file's 5 ms period, not with the running 10 ms
  EXPECT_THAT(cfg::rule_problems(file), IsEmpty());
  EXPECT_THAT(cfg::rule_problems(cfg::with_reloadable(running, file)),
              ElementsAre("safety.sensor_timeout_ms must be >= loop.period_ms (10.0), got 5.0"));
}

}  // namespace
