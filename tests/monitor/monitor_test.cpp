// tank::monitor without sockets: the telemetry line parser and the Prometheus
// exposition, both driven by the telemetry field table, the event hub's bounds.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "json_path.hpp"
#include "tank/ipc/telemetry_json.hpp"

#include "tank/monitor/event_hub.hpp"
#include "tank/monitor/metrics.hpp"
#include "tank/monitor/telemetry_client.hpp"
#include "tank/monitor/telemetry_frame.hpp"

namespace {

using namespace tank::monitor;
using testing::HasSubstr;
using testing::Not;

// A real line (docs/protocols.md), from a tankd whose telemetry had no
// predictor, observer or detector yet.
constexpr const char* kLine =
    R"({"v":2,"seq":305,"cycle":305,"t_s":8240.224183948001,"wall_s":1797195603.974997,"state":"running",)"
    R"("mode":"ftc","level_m":0.06583507410979395,"level_delayed_m":0.022909090909090966,"setpoint_m":0.4,)"
    R"("u_nom_m3_s":0.0006261102734574631,"u_add_m3_s":4.035004245068559,"u_m3_s":0.0002,"flow_m3_s":0.0002,)"
    R"("v_m2":0.05583309884760346,"vdot_m2_s":-0.006935950137631162,"sensor_age_ms":0.0,"faults":[],"rt":true,)"
    R"("law":"saturated_high","driver":{"read":"ok","write":"ok","samples":306,"commands":306,"tx_dropped":0,)"
    R"("rx_discarded":0,"io_errors":0,"reattaches":0,"error_frames":0,"bus_state":"unknown","e2e":{"crc":0,)"
    R"("dlc":0,"repetition":0,"sequence":0,"lost_frames":0,"timeouts":0,"insertion":0}},"timing":{)"
    R"("latency_us":58.902,"compute_us":2.625,"overruns":0,"latency_p50_us":114.0,"latency_p99_us":199.0,)"
    R"("latency_max_us":509.294,"compute_p99_us":8.0}})";

template <typename T>
std::optional<T> value(const Frame& f, std::string_view path) {
  const T* v = f.get<T>(field(path));
  return v == nullptr ? std::nullopt : std::optional<T>(*v);
}
std::optional<double> number(const Frame& f, std::string_view path) { return value<double>(f, path); }
std::optional<std::uint64_t> count(const Frame& f, std::string_view path) { return value<std::uint64_t>(f, path); }
std::optional<std::string> name(const Frame& f, std::string_view path) { return value<std::string>(f, path); }

// The exposition as Prometheus reads it: every family's HELP and TYPE once,
// before its samples, each family's samples together, no series twice.
void expect_well_formed(const std::string& text) {
  std::set<std::string> typed;
  std::set<std::string> series;
  std::string family;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# HELP ", 0) == 0) continue;
    if (line.rfind("# TYPE ", 0) == 0) {
      family = line.substr(7, line.find(' ', 7) - 7);
      EXPECT_TRUE(typed.insert(family).second) << family << " has two TYPE lines";
      continue;
    }
    EXPECT_TRUE(series.insert(line.substr(0, line.rfind(' '))).second) << "a series twice: " << line;
    std::string metric = line.substr(0, line.find_first_of("{ "));
    for (std::string_view suffix : {"_bucket", "_sum", "_count"}) {
      if (metric != family && metric.size() > suffix.size() && metric.ends_with(suffix) &&
          metric.substr(0, metric.size() - suffix.size()) == family) {
        metric = family;
      }
    }
    EXPECT_EQ(metric, family) << "sample outside its family: " << line;
  }
}

// A sample as telemetry's encoder writes it for a tankd with every field set:
// a fault detected (its estimate is null otherwise), a fault in the plant, a
// PumpStatus seen, an experiment playing with a fault emulated, and the
// diagnosis's class `c` with every magnitude (the line shows the one of the
// class; the others are null).
tank::ipc::TelemetrySample full_sample(tank::control::FaultClass c = tank::control::FaultClass::pump) {
  tank::ipc::TelemetrySample s{};
  s.pump_status_seen = true;
  s.pump_flow_m3_s = 1.2e-4;
  s.pump_age_ms = 4.0;
  s.pump_fault_bits = 2;
  s.diagnosis.fault_class = c;
  s.diagnosis.alpha = 0.75;
  s.diagnosis.leak_flow_m3_s = 2.5e-5;
  s.diagnosis.sensor_offset_m = -0.12;
  s.diagnosis.sensor = tank::control::SensorVerdict::jump;
  s.diagnosis.residual_mass_m_s = -1.5e-4;
  s.diagnosis.twin_level_m = 0.52;
  s.diagnosis_onset_ns = 11'000'000'000;
  s.diagnosis_isolated_ns = 12'000'000'000;
  s.cycle = 42;
  s.wall_ns = 1'797'195'603'974'997'000;
  s.state = tank::control::SafetyState::sensor_timeout;
  s.mode = tank::control::ControlMode::active_ftc;
  s.fault_detected = true;
  s.fault_since_ns = 12'500'000'000;
  s.fault_lost_flow_m3_s = 3e-5;
  s.fault_alpha_apparent = 0.7;
  s.plant_faults = tank::drivers::FaultMask{1};
  s.experiment_active = true;
  s.experiment_run = 3;
  s.experiment_t_s = 21.5;
  s.experiment_setpoint_entry = 2;
  s.experiment_emulated = tank::drivers::FaultMask{1};
  s.experiment_sent_flow_m3_s = 0.7e-4;
  s.experiment_true_level_m = 0.41;
  return s;
}

std::string full_line(tank::control::FaultClass c = tank::control::FaultClass::pump) {
  return tank::ipc::encode_telemetry_line(full_sample(c), 7, {1.0, 2.0, 3.0, 4.0});
}

// The encoder's full lines of every fault class in one: each field with the
// value some line gives it (a magnitude is null outside its class), so that
// no field is null.
std::string every_field_line() {
  nlohmann::json merged = nlohmann::json::parse(full_line());
  for (const auto& c : tank::control::kFaultClasses) {
    const nlohmann::json other = nlohmann::json::parse(full_line(c.value));
    for (const tank::ipc::TelemetryField& row : tank::ipc::telemetry_fields()) {
      const nlohmann::json::json_pointer at = tank::test::pointer_of(row.path);
      if (merged.at(at).is_null() && !other.at(at).is_null()) merged[at] = other.at(at);
    }
  }
  return merged.dump();
}

// /metrics of a full line for each fault class: together they hold every
// class's magnitude.
std::vector<std::string> full_renders() {
  std::vector<std::string> out;
  for (const auto& row : tank::control::kFaultClasses) {
    MetricsStore m(0);
    m.on_connected(0);
    m.on_frame(parse_line(full_line(row.value)).frame, 0);
    out.push_back(m.render(0, {}));
  }
  return out;
}

TEST(ParseLine, ARealLine) {
  const ParsedLine p = parse_line(kLine);
  ASSERT_EQ(p.kind, ParsedLine::Kind::frame);
  const Frame& f = p.frame;
  EXPECT_EQ(count(f, "v"), 2U);
  EXPECT_EQ(count(f, "seq"), 305U);
  EXPECT_EQ(name(f, "state"), "running");
  EXPECT_EQ(name(f, "mode"), "ftc");
  EXPECT_EQ(number(f, "level_m"), 0.06583507410979395);
  EXPECT_EQ(number(f, "setpoint_m"), 0.4);
  EXPECT_EQ(count(f, "driver.samples"), 306U);
  EXPECT_EQ(count(f, "driver.e2e.lost_frames"), 0U);
  EXPECT_EQ(number(f, "timing.latency_p99_us"), 199.0);
  EXPECT_EQ(value<bool>(f, "rt"), true);
  EXPECT_EQ(value<std::vector<std::string>>(f, "faults"), std::vector<std::string>{});
  // This tankd had no active FTC: its fields are absent, not errors.
  EXPECT_FALSE(f.has(field("fault.detected")));
  EXPECT_FALSE(f.has(field("delta_hat_m_s")));
}

TEST(ParseLine, EveryFieldOfTheEncodersLineIsRead) {
  const ParsedLine p = parse_line(every_field_line());
  ASSERT_EQ(p.kind, ParsedLine::Kind::frame);
  for (const tank::ipc::TelemetryField& row : tank::ipc::telemetry_fields()) {
    if (row.type() == tank::ipc::FieldType::object) continue;
    EXPECT_TRUE(p.frame.has(row)) << row.path;
  }
  EXPECT_EQ(count(p.frame, "seq"), 7U);
  EXPECT_EQ(name(p.frame, "mode"), "active_ftc");
  EXPECT_EQ(number(p.frame, "fault.since_s"), 12.5);
  EXPECT_EQ(number(p.frame, "timing.latency_p99_us"), 2.0);
}

TEST(ParseLine, ALineMissingAnyOneFieldStillParses) {
  const nlohmann::json full = nlohmann::json::parse(every_field_line());
  for (const tank::ipc::TelemetryField& row : tank::ipc::telemetry_fields()) {
    if (row.type() == tank::ipc::FieldType::object) continue;
    nlohmann::json j = full;
    nlohmann::json* parent = &j;
    for (std::string_view level = row.parent(); !level.empty();) {
      const auto dot = level.find('.');
      parent = &(*parent)[std::string(level.substr(0, dot))];
      level = dot == std::string_view::npos ? std::string_view{} : level.substr(dot + 1);
    }
    ASSERT_EQ(parent->erase(std::string(row.key())), 1U) << row.path;
    const ParsedLine p = parse_line(j.dump());
    ASSERT_EQ(p.kind, ParsedLine::Kind::frame) << row.path;
    EXPECT_FALSE(p.frame.has(row)) << row.path;
    for (const tank::ipc::TelemetryField& other : tank::ipc::telemetry_fields()) {
      if (other.type() != tank::ipc::FieldType::object && &other != &row) {
        EXPECT_TRUE(p.frame.has(other)) << other.path << " without " << row.path;
      }
    }
    MetricsStore m(0);
    m.on_connected(0);
    m.on_frame(p.frame, 0);
    expect_well_formed(m.render(0, {}));
  }
}

TEST(ParseLine, AnObjectMissingTakesItsFieldsWithIt) {
  nlohmann::json j = nlohmann::json::parse(every_field_line());
  j.erase("driver");
  j["timing"] = "not an object";
  const ParsedLine p = parse_line(j.dump());
  ASSERT_EQ(p.kind, ParsedLine::Kind::frame);
  for (const tank::ipc::TelemetryField& row : tank::ipc::telemetry_fields()) {
    if (row.type() == tank::ipc::FieldType::object) continue;
    const bool gone = row.path.starts_with("driver.") || row.path.starts_with("timing.");
    EXPECT_EQ(p.frame.has(row), !gone) << row.path;
  }
}

TEST(ParseLine, UnknownFieldsAreIgnored) {
  const ParsedLine p = parse_line(
      R"({"v":3,"seq":1,"state":"running","mode":"active_ftc","level_m":0.4,"prediction_m":0.41,)"
      R"("delta_hat_m_s":-0.0012,"fault":{"detected":true,"since_s":12.5,"alpha_apparent":0.7,"new_estimate":1},)"
      R"("new_thing":{"a":[1]},"driver":{"e2e":{"crc":2,"new_class":7},"babble_frames":4},"timing":{"overruns":3}})");
  ASSERT_EQ(p.kind, ParsedLine::Kind::frame);
  const Frame& f = p.frame;
  EXPECT_EQ(count(f, "v"), 3U);
  EXPECT_EQ(name(f, "mode"), "active_ftc");
  EXPECT_EQ(number(f, "prediction_m"), 0.41);
  EXPECT_EQ(number(f, "delta_hat_m_s"), -0.0012);
  EXPECT_EQ(value<bool>(f, "fault.detected"), true);
  EXPECT_EQ(number(f, "fault.alpha_apparent"), 0.7);
  EXPECT_EQ(count(f, "driver.e2e.crc"), 2U);
  EXPECT_EQ(count(f, "timing.overruns"), 3U);
  MetricsStore m(0);
  m.on_connected(0);
  m.on_frame(f, 0);
  const std::string text = m.render(0, {});
  EXPECT_THAT(text, HasSubstr("tank_e2e_errors_total{class=\"crc\"} 2\n"));
  EXPECT_THAT(text, Not(HasSubstr("new_class")));
  EXPECT_THAT(text, Not(HasSubstr("new_thing")));
}

TEST(ParseLine, NullsAndWrongTypesAreAbsentNotErrors) {
  const ParsedLine p = parse_line(
      R"({"seq":2,"level_m":null,"setpoint_m":"0.4","state":5,"mode":"Not A Name","faults":["leak",3,"x y"],)"
      R"("cycle":-1,"rt":1,"driver":{"samples":1.5}})");
  ASSERT_EQ(p.kind, ParsedLine::Kind::frame);
  for (std::string_view path : {"level_m", "setpoint_m", "state", "mode", "cycle", "rt", "driver.samples"}) {
    EXPECT_FALSE(p.frame.has(field(path))) << path;
  }
  EXPECT_EQ(value<std::vector<std::string>>(p.frame, "faults"), std::vector<std::string>{"leak"});
}

TEST(ParseLine, RefusalsAndGarbage) {
  const ParsedLine refused = parse_line(R"j({"error":"too many telemetry clients (max 64)"})j");
  EXPECT_EQ(refused.kind, ParsedLine::Kind::refused);
  EXPECT_EQ(refused.error, "too many telemetry clients (max 64)");
  EXPECT_EQ(parse_line("garbage").kind, ParsedLine::Kind::invalid);
  EXPECT_EQ(parse_line("[1,2]").kind, ParsedLine::Kind::invalid);
  EXPECT_EQ(parse_line(R"({"seq":)").kind, ParsedLine::Kind::invalid);
}

TEST(ParseLine, APathTheTableDoesNotHaveIsAProgrammingError) {
  EXPECT_THROW(field("no_such_field_m"), std::logic_error);
  EXPECT_NO_THROW(field("driver.e2e.crc"));
}

TEST(Metrics, DownExportsOnlyTheMonitorsOwn) {
  MetricsStore m(0);
  const std::string text = m.render(2'500'000'000, {});
  EXPECT_THAT(text, HasSubstr("\ntank_up 0\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_telemetry_age_seconds 2.5\n"));
  EXPECT_THAT(text, HasSubstr("tank_loop_latency_seconds_count 0\n"));
  EXPECT_THAT(text, Not(HasSubstr("tank_level_meters")));
  EXPECT_THAT(text, Not(HasSubstr("tank_safety_state")));
  expect_well_formed(text);
}

// The sample lines a row of the table gives for a line that has it.
std::vector<std::string> expected_series(const tank::ipc::TelemetryField& row) {
  const tank::ipc::Metric& m = row.metric;
  const auto labelled = [&](std::string_view value) {
    return std::string(m.name) + "{" + std::string(m.label) + "=\"" + std::string(value) + "\"} ";
  };
  switch (row.type()) {
    case tank::ipc::FieldType::name:
    case tank::ipc::FieldType::names: {
      std::vector<std::string> v;
      for (std::string_view n : row.names) v.push_back(labelled(n));
      return v;
    }
    default: return {m.label_value.empty() ? std::string(m.name) + " " : labelled(m.label_value)};
  }
}

TEST(Metrics, EveryExportedRowOfTheTableIsOnMetricsForAFullLine) {
  MetricsStore m(0);
  m.on_connected(0);
  m.on_frame(parse_line(full_line()).frame, 0);
  const std::string text = m.render(0, {});
  expect_well_formed(text);
  const std::vector<std::string> renders = full_renders();
  std::size_t exported = 0;
  for (const tank::ipc::TelemetryField& row : tank::ipc::telemetry_fields()) {
    if (!row.metric.exported()) continue;
    ++exported;
    EXPECT_TRUE(row.metric.name.starts_with("tank_")) << row.path;
    EXPECT_EQ(row.metric.type == tank::ipc::MetricType::counter, row.metric.name.ends_with("_total")) << row.path;
    const std::string type = row.metric.type == tank::ipc::MetricType::counter ? "counter" : "gauge";
    // A magnitude of the diagnosis shows for its own class: in one of the renders.
    for (const std::string& series : expected_series(row)) {
      const std::string head = "\n# TYPE " + std::string(row.metric.name) + " " + type + "\n";
      const bool found = std::any_of(renders.begin(), renders.end(), [&](const std::string& t) {
        return t.find(head) != std::string::npos && t.find("\n" + series) != std::string::npos;
      });
      EXPECT_TRUE(found) << row.path << ": " << series;
    }
    for (const std::string& t : renders) expect_well_formed(t);
  }
  EXPECT_GT(exported, 40U);
  // The values in base units: ms and µs to seconds.
  EXPECT_THAT(text, HasSubstr("\ntank_loop_latency_p99_seconds 2e-06\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_fault_since_seconds 12.5\n"));
  EXPECT_THAT(text, HasSubstr("tank_safety_state{state=\"sensor_timeout\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_fault_active{fault=\"sensor_timeout\"} 1\n"));
}

TEST(Metrics, TheDiagnosisAndThePumpsReportInBaseUnits) {
  MetricsStore m(0);
  m.on_connected(0);
  m.on_frame(parse_line(full_line(tank::control::FaultClass::leak)).frame, 0);
  const std::string text = m.render(0, {});
  expect_well_formed(text);
  // Every class of the table in the state set, the current one 1.
  for (const auto& row : tank::control::kFaultClasses) {
    const std::string v = row.value == tank::control::FaultClass::leak ? "1" : "0";
    EXPECT_THAT(text, HasSubstr("tank_fault_class{class=\"" + std::string(row.name) + "\"} " + v + "\n"));
  }
  EXPECT_THAT(text, HasSubstr("tank_sensor_check{verdict=\"jump\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_fault_leak_flow_cubic_meters_per_second 2.5e-05\n"));
  EXPECT_THAT(text, Not(HasSubstr("\ntank_fault_alpha_ratio "))) << "null outside class pump: no sample";
  EXPECT_THAT(text, Not(HasSubstr("\ntank_fault_sensor_offset_meters ")));
  EXPECT_THAT(text, HasSubstr("\ntank_pump_flow_cubic_meters_per_second 0.00012\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_pump_status_age_seconds 0.004\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_pump_fault_mask 2\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_residual_mass_meters_per_second -0.00015\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_twin_level_meters 0.52\n"));

  // Before the first PumpStatus its metrics have no sample.
  tank::ipc::TelemetrySample s = full_sample();
  s.pump_status_seen = false;
  m.on_frame(parse_line(tank::ipc::encode_telemetry_line(s, 8, {})).frame, 0);
  const std::string none = m.render(0, {});
  EXPECT_THAT(none, Not(HasSubstr("\ntank_pump_flow_cubic_meters_per_second ")));
  EXPECT_THAT(none, Not(HasSubstr("\ntank_pump_status_age_seconds ")));
}

// Every metric name on a full line's /metrics, with a histogram's series.
std::set<std::string> exported_names() {
  std::set<std::string> names;
  for (const std::string& text : full_renders()) {  // each class's magnitude with its class
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      if (line.starts_with("# TYPE ")) line = line.substr(7);  // a histogram's own name
      if (line.starts_with("#")) continue;
      names.insert(line.substr(0, line.find_first_of("{ ")));
    }
  }
  return names;
}

// The alert rules, their tests, the docs and the scripts that read /metrics
// name only metrics the monitor exports: a renamed row cannot leave a rule
// that never fires behind.
TEST(Metrics, EveryMetricTheRulesDocsAndScriptsNameIsExported) {
  const std::set<std::string> names = exported_names();
  const std::filesystem::path src = TANK_SOURCE_DIR;
  std::vector<std::filesystem::path> files = {src / "config/prometheus/tankd-alerts.yml",
                                              src / "tests/monitor/tankd-alerts.test.yml", src / "docs/monitoring.md",
                                              src / "hil/uml/systemd-boot/check_results.py"};
  for (const auto& e : std::filesystem::directory_iterator(src / "tests/monitor")) {
    if (e.path().extension() == ".py") files.push_back(e.path());
  }
  const std::regex metric("tank_[a-z0-9_]*[a-z0-9]");
  std::size_t seen = 0;
  for (const auto& path : files) {
    std::ifstream in(path);
    ASSERT_TRUE(in) << path;
    bool renames = false;  // monitoring.md's table of the old names
    for (std::string line; std::getline(in, line);) {
      if (line.starts_with("**Renamed with telemetry schema version")) renames = true;
      if (line.starts_with("New in version")) renames = false;
      if (renames) continue;
      for (auto it = std::sregex_iterator(line.begin(), line.end(), metric); it != std::sregex_iterator(); ++it) {
        ++seen;
        EXPECT_TRUE(names.contains(it->str())) << path.string() << ": " << it->str() << " is not exported";
      }
    }
  }
  EXPECT_GT(seen, 100U);
}

TEST(Metrics, UpExportsTankdsValuesInBaseUnitsAndStateSets) {
  MetricsStore m(0);
  m.on_connected(0);
  m.on_frame(parse_line(kLine).frame, 1'000'000'000);
  const std::string text = m.render(1'250'000'000, {});
  expect_well_formed(text);
  EXPECT_THAT(text, HasSubstr("\ntank_up 1\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_telemetry_age_seconds 0.25\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_telemetry_schema_version 2\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_level_meters 0.06583507410979395\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_setpoint_meters 0.4\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_flow_cubic_meters_per_second 2e-04\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_loop_latency_p99_seconds 0.000198999"));
  EXPECT_THAT(text, HasSubstr("\ntank_sensor_age_seconds 0\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_loop_realtime 1\n"));
  EXPECT_THAT(text, HasSubstr("# TYPE tank_safety_state gauge\n"));
  EXPECT_THAT(text, HasSubstr("tank_safety_state{state=\"running\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_safety_state{state=\"sensor_timeout\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_control_mode{mode=\"ftc\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_law_status{status=\"saturated_high\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_can_bus_state{state=\"unknown\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("# TYPE tank_loop_overruns_total counter\ntank_loop_overruns_total 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_e2e_errors_total{class=\"crc\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_driver_errors_total{class=\"io_error\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_e2e_lost_frames_total 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_loop_latency_seconds_bucket{le=\"5e-05\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_loop_latency_seconds_bucket{le=\"1e-04\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_loop_latency_seconds_count 1\n"));
  // No active FTC in this line: no fault estimate, no detector.
  EXPECT_THAT(text, Not(HasSubstr("tank_fault_detected")));
  EXPECT_THAT(text, Not(HasSubstr("tank_delta_hat")));
}

TEST(Metrics, UnknownStatesAndActiveFtcFieldsAreExported) {
  MetricsStore m(0);
  m.on_connected(0);
  m.on_frame(parse_line(R"({"seq":1,"state":"degraded","mode":"active_ftc","delta_hat_m_s":-0.002,)"
                        R"("fault":{"detected":true,"lost_flow_m3_s":3e-5},"faults":["leak","new_fault"]})")
                 .frame,
             0);
  const std::string text = m.render(0, {});
  expect_well_formed(text);
  EXPECT_THAT(text, HasSubstr("tank_safety_state{state=\"running\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_safety_state{state=\"degraded\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_control_mode{mode=\"active_ftc\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_delta_hat_meters_per_second -0.002\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_fault_detected 1\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_fault_lost_flow_cubic_meters_per_second 3e-05\n"));
  EXPECT_THAT(text, HasSubstr("tank_fault_active{fault=\"leak\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_fault_active{fault=\"additive\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_fault_active{fault=\"new_fault\"} 1\n"));
}

TEST(Metrics, ABabblingNodeIsExportedAsStateFaultAndBusCounters) {
  MetricsStore m(0);
  m.on_connected(0);
  m.on_frame(parse_line(R"({"seq":1,"state":"babbling","mode":"active_ftc","faults":["babbling"],)"
                        R"("driver":{"read":"ok","rx_bound_hits":17,"rx_overflows":4,"babbling":true,)"
                        R"("babble_events":2,"sensor_frames_hz":9100.5}})")
                 .frame,
             0);
  const std::string text = m.render(0, {});
  // babbling is one of the safety layer's own states, so it is listed among
  // the known ones, and the other states, every fault type too, are listed at 0.
  EXPECT_THAT(text, HasSubstr("tank_safety_state{state=\"babbling\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_safety_state{state=\"sensor_nan\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_fault_active{fault=\"babbling\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("tank_fault_active{fault=\"sensor_silence\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("tank_control_mode{mode=\"nominal\"} 0\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_bus_babbling 1\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_bus_babble_events_total 2\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_bus_sensor_frame_rate_hertz 9100.5\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_driver_rx_bound_hits_total 17\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_driver_rx_overflows_total 4\n"));
  // A family the line has no field of is left out.
  EXPECT_THAT(text, Not(HasSubstr("tank_driver_errors_total")));
}

TEST(Metrics, SeqGapsCountLostLinesPerConnection) {
  MetricsStore m(0);
  m.on_connected(0);
  for (const char* line : {R"({"seq":0})", R"({"seq":1})", R"({"seq":5})", R"({"seq":6})"}) {
    m.on_frame(parse_line(line).frame, 0);
  }
  m.on_disconnected(0);
  m.on_connected(0);  // a restarted tankd numbers from 0 again: no gap
  m.on_frame(parse_line(R"({"seq":0})").frame, 0);
  const std::string text = m.render(0, {});
  EXPECT_THAT(text, HasSubstr("\ntank_telemetry_lines_lost_total 3\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_telemetry_lines_total 5\n"));
  EXPECT_THAT(text, HasSubstr("\ntank_telemetry_connects_total 2\n"));
}

TEST(Metrics, DisconnectHidesTankdsValues) {
  MetricsStore m(0);
  m.on_connected(0);
  m.on_frame(parse_line(kLine).frame, 0);
  m.on_disconnected(0);
  const std::string text = m.render(0, {});
  EXPECT_THAT(text, HasSubstr("\ntank_up 0\n"));
  EXPECT_THAT(text, Not(HasSubstr("tank_level_meters")));
  EXPECT_THAT(text, HasSubstr("\ntank_telemetry_lines_total 1\n"));
}

TEST(FormatValue, ShortestRoundTripAndSpecials) {
  EXPECT_EQ(format_value(0.1), "0.1");
  EXPECT_EQ(format_value(1797195603.974997), "1797195603.974997");
  EXPECT_EQ(format_value(std::numeric_limits<double>::quiet_NaN()), "NaN");
  EXPECT_EQ(format_value(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(format_value(-std::numeric_limits<double>::infinity()), "-Inf");
}

TEST(Events, SampleEventCarriesWhatThePagePlotsUnderTelemetrysNames) {
  const std::string e = sample_event(parse_line(kLine).frame);
  EXPECT_THAT(e, testing::StartsWith("event: sample\ndata: {"));
  EXPECT_THAT(e, testing::EndsWith("}\n\n"));
  const nlohmann::json d = nlohmann::json::parse(e.substr(std::string_view("event: sample\ndata: ").size()));
  EXPECT_EQ(d["level_m"], 0.06583507410979395);
  EXPECT_EQ(d["wall_s"], 1797195603.974997);
  EXPECT_EQ(d["state"], "running");
  EXPECT_EQ(d["timing"]["latency_p99_us"], 199.0);
  EXPECT_EQ(d["timing"]["overruns"], 0);
  EXPECT_EQ(d["faults"], nlohmann::json::array());
  // Not in this line, so not in the event: the page tells an older tankd by it.
  EXPECT_FALSE(d.contains("delta_hat_m_s"));
  EXPECT_FALSE(d.contains("fault"));
  // Only what the page draws.
  EXPECT_FALSE(d.contains("driver"));
  EXPECT_FALSE(d["timing"].contains("compute_us"));
  const nlohmann::json full = nlohmann::json::parse(
      sample_event(parse_line(full_line()).frame).substr(std::string_view("event: sample\ndata: ").size()));
  EXPECT_EQ(full["fault"]["detected"], true);
  EXPECT_EQ(full["delta_hat_m_s"], 0.0);
  // The diagnosis the page shows beside the state: the class, its magnitude (null outside its class), the check.
  EXPECT_EQ(full["fault"]["class"], "pump");
  EXPECT_EQ(full["fault"]["alpha"], 0.75);
  EXPECT_FALSE(full["fault"].contains("leak_flow_m3_s")) << "null in the line: left out, as an absent field";
  EXPECT_EQ(full["fault"]["sensor_check"], "jump");
  EXPECT_FALSE(full.contains("residual")) << "the residuals are for /metrics, not the page";
  const std::string s = status_event(false, "tankd not running", 12.5);
  EXPECT_EQ(s, "event: status\ndata: {\"reason\":\"tankd not running\",\"up\":false,\"wall_s\":12.5}\n\n");
}

}  // namespace
