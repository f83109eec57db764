// The telemetry field table (telemetry_fields.hpp): its rows are well formed,
// follow the naming rule, and each row's reader is what the line, `status`
// and the generated reference carry.
//
// The readers are exercised on samples of random bytes (every member that a
// random byte pattern cannot be, the enums and bools, is set explicitly), so
// that a new numeric field is covered without a line here.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstdlib>
#include <iterator>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "json_path.hpp"
#include "tank/ipc/telemetry_fields.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "temp_dir.hpp"

namespace {

using nlohmann::json;
using tank::ipc::FieldType;
using tank::ipc::MetricType;
using tank::ipc::TelemetryField;
using tank::ipc::TelemetryRecord;
using tank::ipc::TelemetrySample;
using tank::ipc::TimingSummary;
using tank::ipc::telemetry_fields;

static_assert(std::is_trivially_copyable_v<TelemetrySample>);

// A sample of random bytes, with valid enums and bools.
TelemetrySample random_sample(std::mt19937_64& rng) {
  TelemetrySample s;
  auto* bytes = reinterpret_cast<unsigned char*>(&s);
  for (std::size_t i = 0; i < sizeof s; ++i) bytes[i] = static_cast<unsigned char>(rng());
  s.state = static_cast<tank::control::SafetyState>(rng() % tank::control::kSafetyStateCount);
  s.mode = static_cast<tank::control::ControlMode>(rng() % 3);
  s.law_status = static_cast<tank::control::ControlStatus>(rng() % 5);
  s.read_status = static_cast<tank::drivers::DriverStatus>(rng() % 4);
  s.write_status = static_cast<tank::drivers::DriverStatus>(rng() % 4);
  s.rt = (rng() & 1U) != 0;
  s.fault_detected = true;  // else the fault estimate's fields are null
  s.bus.babbling = (rng() & 1U) != 0;
  s.bus.bus_state = static_cast<std::uint8_t>(rng() % 5);
  s.bus.babble_cause = 0;
  s.pump_status_seen = true;  // else the pump's fields are null
  s.diagnosis.fault_class = static_cast<tank::control::FaultClass>(rng() % tank::control::kFaultClassCount);
  s.diagnosis.sensor = static_cast<tank::control::SensorVerdict>(rng() % std::size(tank::control::kSensorVerdicts));
  s.diagnosis.accommodation_limit = (rng() & 1U) != 0;
  s.diagnosis.accommodation_impossible = (rng() & 1U) != 0;
  s.diagnosis.stop_requested = (rng() & 1U) != 0;
  s.experiment_active = true;  // else the experiment's time and entry are null
  s.experiment_ended = static_cast<tank::experiment::ExperimentEnd>(rng() % std::size(tank::experiment::kExperimentEnds));
  return s;
}

TimingSummary random_timing(std::mt19937_64& rng) {
  return {std::bit_cast<double>(rng()), std::bit_cast<double>(rng()), std::bit_cast<double>(rng()),
          std::bit_cast<double>(rng())};
}

json::json_pointer pointer(std::string_view path) { return tank::test::pointer_of(path); }

// The values in `j` that are not objects (an array is one value).
std::size_t leaves_of(const json& j) {
  if (!j.is_object()) return 1;
  std::size_t n = 0;
  for (const auto& v : j) n += leaves_of(v);
  return n;
}

// The JSON value a row gives for a record, as plain json.
json value_of(const TelemetryField& f, const TelemetryRecord& r) { return json::parse(tank::ipc::field_value(f, r).dump()); }

// ------------------------------------------------------------------ the rows

TEST(TelemetryFields, PathsAreUniqueAndEachParentIsAnObjectRowBeforeIt) {
  std::set<std::string_view> seen_objects;
  std::set<std::string_view> seen;
  for (const TelemetryField& f : telemetry_fields()) {
    EXPECT_TRUE(seen.insert(f.path).second) << f.path << " appears twice";
    if (!f.parent().empty()) {
      EXPECT_TRUE(seen_objects.contains(f.parent())) << f.path << ": no object row before it";
    }
    if (f.type() == FieldType::object) seen_objects.insert(f.path);
    EXPECT_FALSE(f.meaning.empty()) << f.path;
    EXPECT_EQ(tank::ipc::find_telemetry_field(f.path), &f);
  }
  EXPECT_EQ(tank::ipc::find_telemetry_field("no_such_field"), nullptr);
  EXPECT_EQ(telemetry_fields().front().path, "v") << "a reader finds the version first";
  const TelemetryField& crc = *tank::ipc::find_telemetry_field("driver.e2e.crc");
  EXPECT_EQ(crc.key(), "crc");
  EXPECT_EQ(crc.parent(), "driver.e2e");
  EXPECT_EQ(tank::ipc::find_telemetry_field("level_m")->parent(), "");
}

// The naming rule: a quantity is `<quantity>_<unit>`.
TEST(TelemetryFields, KeysSayTheirUnit) {
  const std::map<std::string_view, std::string_view> suffix{
      {"m", "_m"},   {"m³/s", "_m3_s"}, {"m²", "_m2"}, {"m²/s", "_m2_s"}, {"m/s", "_m_s"},
      {"s", "_s"},   {"ms", "_ms"},     {"µs", "_us"}, {"Hz", "_hz"}};
  for (const TelemetryField& f : telemetry_fields()) {
    for (char c : f.key()) EXPECT_TRUE((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_') << f.path;
    if (f.unit.empty()) continue;  // a count, a flag, a name, or a ratio (fault.alpha_apparent)
    const auto it = suffix.find(f.unit);
    ASSERT_NE(it, suffix.end()) << f.path << ": unit " << f.unit << " has no suffix in this test's list";
    EXPECT_TRUE(f.key().ends_with(it->second)) << f.path << " must end in " << it->second;
  }
}

TEST(TelemetryFields, NameFieldsListTheirValues) {
  for (const TelemetryField& f : telemetry_fields()) {
    const bool named = f.type() == FieldType::name || f.type() == FieldType::names;
    EXPECT_EQ(named, !f.names.empty()) << f.path;
    std::set<std::string_view> unique(f.names.begin(), f.names.end());
    EXPECT_EQ(unique.size(), f.names.size()) << f.path << " lists a value twice";
  }
}

// The Prometheus mapping, as telemetry_fields.hpp says to read it.
TEST(TelemetryFields, MetricsFollowThePrometheusRules) {
  const std::map<std::string_view, std::pair<std::string_view, double>> base{
      {"m", {"_meters", 1.0}},
      {"m³/s", {"_cubic_meters_per_second", 1.0}},
      {"m²", {"_square_meters", 1.0}},
      {"m²/s", {"_square_meters_per_second", 1.0}},
      {"m/s", {"_meters_per_second", 1.0}},
      {"s", {"_seconds", 1.0}},
      {"ms", {"_seconds", 1e-3}},
      {"µs", {"_seconds", 1e-6}},
      {"Hz", {"_hertz", 1.0}}};
  std::map<std::string_view, const TelemetryField*> family;
  std::set<std::string> series;
  for (const TelemetryField& f : telemetry_fields()) {
    const auto& m = f.metric;
    if (!m.exported()) {
      EXPECT_TRUE(m.name.empty() && m.help.empty() && m.label.empty()) << f.path << ": not exported, yet named";
      continue;
    }
    EXPECT_NE(f.type(), FieldType::object) << f.path;
    EXPECT_TRUE(m.name.starts_with("tank_")) << m.name;
    for (char c : m.name) EXPECT_TRUE((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_') << m.name;
    EXPECT_FALSE(m.help.empty()) << m.name;
    EXPECT_EQ(m.type == MetricType::counter, m.name.ends_with("_total")) << m.name << ": counters, and only they, end in _total";
    if (m.type == MetricType::counter) {
      EXPECT_EQ(f.type(), FieldType::count) << m.name;
    }
    if (const auto it = base.find(f.unit); it != base.end()) {
      EXPECT_TRUE(m.name.ends_with(it->second.first)) << m.name << " must end in its base unit " << it->second.first;
      EXPECT_DOUBLE_EQ(m.scale, it->second.second) << m.name << ": the scale converts " << f.unit << " to base units";
    } else {
      EXPECT_TRUE(f.unit.empty()) << f.path << ": unit " << f.unit << " has no base unit in this test's list";
      EXPECT_EQ(m.scale, 1.0) << m.name;
    }
    const bool state_set = f.type() == FieldType::name || f.type() == FieldType::names;
    if (state_set) {
      EXPECT_FALSE(m.label.empty()) << m.name << ": a state set needs its label";
      EXPECT_TRUE(m.label_value.empty()) << m.name << ": a state set's label values are the field's names";
    } else {
      EXPECT_EQ(m.label.empty(), m.label_value.empty()) << m.name;
    }
    // Rows sharing a name are one family: one type and help, distinct series.
    const auto [it, first] = family.emplace(m.name, &f);
    if (!first) {
      EXPECT_EQ(it->second->metric.type, m.type) << m.name;
      EXPECT_EQ(it->second->metric.help, m.help) << m.name;
      EXPECT_FALSE(state_set) << m.name << ": a state set is a family of its own";
    }
    EXPECT_TRUE(series.insert(std::string(m.name) + "{" + std::string(m.label_value) + "}").second)
        << m.name << "{" << m.label << "=\"" << m.label_value << "\"} twice";
  }
}

// ---------------------------------------------------------------- the readers

TEST(TelemetryFields, EveryReaderGivesTheLinesValue) {
  std::mt19937_64 rng(20261);
  std::map<std::string_view, std::set<std::string>> values;  // path -> the values seen
  // Every fault class in turn: a magnitude is null outside its class.
  for (int i = 0; i < 8 * static_cast<int>(tank::control::kFaultClassCount); ++i) {
    TelemetrySample s = random_sample(rng);
    s.diagnosis.fault_class = static_cast<tank::control::FaultClass>(i % tank::control::kFaultClassCount);
    const TelemetryRecord r{s, rng(), random_timing(rng)};
    const json line = json::parse(tank::ipc::encode_telemetry_line(s, r.seq, r.timing));
    std::size_t leaves = 0;
    for (const TelemetryField& f : telemetry_fields()) {
      ASSERT_TRUE(line.contains(pointer(f.path))) << f.path << " is not in the line";
      const json& in_line = line.at(pointer(f.path));
      if (f.type() == FieldType::object) {
        EXPECT_TRUE(in_line.is_object()) << f.path;
        continue;
      }
      ++leaves;
      EXPECT_EQ(in_line, value_of(f, r)) << f.path;
      values[f.path].insert(in_line.dump());
      switch (f.type()) {
        case FieldType::object: break;
        case FieldType::number: EXPECT_TRUE(in_line.is_number() || in_line.is_null()) << f.path; break;
        case FieldType::count: EXPECT_TRUE(in_line.is_number_unsigned()) << f.path; break;
        case FieldType::flag: EXPECT_TRUE(in_line.is_boolean()) << f.path; break;
        case FieldType::name: {
          const std::string v = in_line.get<std::string>();
          EXPECT_NE(std::find(f.names.begin(), f.names.end(), v), f.names.end()) << f.path << " = " << v;
          break;
        }
        case FieldType::names:
          for (const auto& v : in_line) {
            EXPECT_NE(std::find(f.names.begin(), f.names.end(), v.get<std::string>()), f.names.end()) << f.path;
          }
          break;
      }
    }
    EXPECT_EQ(leaves_of(line), leaves) << "nothing in the line but the rows: " << line.dump();
  }
  // Each reader reads the record: its value follows the samples (only the
  // constant rows, and flags and names that the draws happened to repeat, may
  // not change).
  for (const TelemetryField& f : telemetry_fields()) {
    if (f.type() == FieldType::object) continue;
    if (f.constant) {
      EXPECT_EQ(values[f.path].size(), 1U) << f.path << " is constant";
    } else if (f.type() == FieldType::number || f.type() == FieldType::count) {
      EXPECT_GT(values[f.path].size(), 4U) << f.path << ": its reader does not follow the sample";
    }
  }
}

TEST(TelemetryFields, NoTwoRowsReadTheSameValue) {
  // A row that reads another row's member (a copy-paste slip) shows as two
  // equal values in a sample of random bytes.
  std::mt19937_64 rng(4711);
  for (int i = 0; i < 4; ++i) {
    const TelemetrySample s = random_sample(rng);
    const TelemetryRecord r{s, rng(), random_timing(rng)};
    std::map<std::string, std::string_view> seen;  // value -> path
    for (const TelemetryField& f : telemetry_fields()) {
      if (f.constant || (f.type() != FieldType::number && f.type() != FieldType::count)) continue;
      const json v = value_of(f, r);
      if (v.is_null()) continue;  // a NaN drawn
      const auto [it, fresh] = seen.emplace(v.dump(), f.path);
      EXPECT_TRUE(fresh) << f.path << " and " << it->second << " give the same value " << v;
    }
  }
}

TEST(TelemetryFields, StatusHasTheSharedFieldsWithTheLinesValues) {
  std::mt19937_64 rng(99);
  const TelemetrySample s = random_sample(rng);
  const json line = json::parse(tank::ipc::encode_telemetry_line(s, 5, TimingSummary{}));
  json status = json::object();
  tank::ipc::put_status_fields(status, s);
  std::size_t shared = 0;
  for (const TelemetryField& f : telemetry_fields()) {
    if (!f.in_status || f.type() == FieldType::object) continue;
    ++shared;
    ASSERT_TRUE(status.contains(pointer(f.path))) << f.path;
    EXPECT_EQ(status.at(pointer(f.path)), line.at(pointer(f.path))) << f.path;
  }
  EXPECT_EQ(leaves_of(status), shared) << status.dump();
  for (const char* path : {"level_m", "setpoint_m", "flow_m3_s", "prediction_m", "delta_hat_m_s", "fault.detected"}) {
    EXPECT_TRUE(status.contains(pointer(path))) << path << ": status shares it with telemetry";
  }
}

TEST(TelemetryFields, FaultEstimateIsNullWhileNoneIsDetected) {
  std::mt19937_64 rng(7);
  TelemetrySample s = random_sample(rng);
  s.fault_detected = false;
  const json line = json::parse(tank::ipc::encode_telemetry_line(s, 0, TimingSummary{}));
  for (const char* k : {"since_s", "lost_flow_m3_s", "alpha_apparent"}) {
    EXPECT_TRUE(line["fault"][k].is_null()) << k;
  }
}

// ------------------------------------------------------- the generated reference

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

int run_check(const std::string& dir) {
  const std::string cmd = std::string("'") + TANK_TELEMETRY_REFERENCE + "' --check '" + dir + "' >/dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(TelemetryReference, CheckFailsOnAStaleSchemaOrDocAndPassesOnFreshOnes) {
  tank::test::TempDir dir;
  const std::filesystem::path root = dir.file("tree");
  const std::string schema = read(TANK_SOURCE_DIR "/config/telemetry.schema.json");
  const std::string doc = read(TANK_SOURCE_DIR "/docs/protocols.md");
  const std::string monitoring = read(TANK_SOURCE_DIR "/docs/monitoring.md");
  write(root / "config/telemetry.schema.json", schema);
  write(root / "docs/protocols.md", doc);
  write(root / "docs/monitoring.md", monitoring);
  EXPECT_EQ(run_check(root), 0) << "the committed files are up to date (telemetry.reference_up_to_date)";

  std::string stale = schema;
  stale.replace(stale.find("\"level_m\""), 9, "\"x\"");
  write(root / "config/telemetry.schema.json", stale);
  EXPECT_EQ(run_check(root), 1) << "a schema edited by hand is stale";
  write(root / "config/telemetry.schema.json", schema);

  std::string stale_doc = doc;
  const auto row = stale_doc.find("| `level_m` |");
  ASSERT_NE(row, std::string::npos);
  stale_doc.replace(row, 13, "| `x` |");
  write(root / "docs/protocols.md", stale_doc);
  EXPECT_EQ(run_check(root), 1) << "a doc table edited by hand is stale";
  write(root / "docs/protocols.md", doc);

  std::string stale_metrics = monitoring;
  const auto metric = stale_metrics.find("| `tank_level_meters` |");
  ASSERT_NE(metric, std::string::npos);
  stale_metrics.replace(metric, 23, "| `tank_x_meters` |");
  write(root / "docs/monitoring.md", stale_metrics);
  EXPECT_EQ(run_check(root), 1) << "the metric table edited by hand is stale";
  write(root / "docs/monitoring.md", monitoring);
  EXPECT_EQ(run_check(root), 0);
}

}  // namespace
