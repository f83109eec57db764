// The telemetry line: its fields, types, nulls and faults as the encoder
// writes them, and the generated JSON Schema they validate against (with
// additionalProperties forbidden: every field written is described).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/config/fault_table.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "temp_dir.hpp"

namespace {

using nlohmann::json;
using tank::control::ControlMode;
using tank::control::ControlStatus;
using tank::control::SafetyState;
using tank::ipc::encode_telemetry_line;
using tank::ipc::TelemetrySample;
using tank::ipc::TimingSummary;
using tank::test::TempDir;
using tank::drivers::DriverStatus;
using FaultType = tank::config::FaultType;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

tank::drivers::FaultMask bit(FaultType t) { return static_cast<tank::drivers::FaultMask>(1U << static_cast<unsigned>(t)); }

TelemetrySample typical_sample(std::uint64_t cycle = 1234) {
  TelemetrySample s;
  s.cycle = cycle;
  s.t_ns = 12'340'000'000 + static_cast<std::int64_t>(cycle) * 10'000'000;
  s.wall_ns = 1'700'000'000'123'456'789;
  s.state = SafetyState::running;
  s.mode = ControlMode::ftc;
  s.law_status = ControlStatus::ok;
  s.rt = true;
  s.level_m = 0.3987 + 1e-4 * std::sin(static_cast<double>(cycle));
  s.level_delayed_m = 0.3981;
  s.setpoint_m = 0.4;
  s.u_nom_m3_s = 1.21e-4;
  s.u_add_m3_s = 3.4e-6;
  s.u_m3_s = 1.244e-4;
  s.flow_m3_s = 1.244e-4;
  s.v_m2 = 8.45e-7;
  s.vdot_m2_s = -1.2e-8;
  s.sensor_age_ms = 3.5;
  s.plant_faults = 0;
  s.read_status = DriverStatus::ok;
  s.write_status = DriverStatus::ok;
  s.latency_ns = 42'000;
  s.compute_ns = 7'500;
  s.overruns = 2;
  s.driver = {cycle, cycle, 1, 2, 3, 4};
  s.bus.rx_bound_hits = 17;
  s.bus.rx_overflows = 250;
  s.bus.babbling = true;
  s.bus.babble_events = 2;
  s.bus.sensor_frames_hz = 9100.0;
  return s;
}

const TimingSummary kTiming{21.5, 80.25, 140.0, 12.0};

json parse_line(const std::string& line) {
  EXPECT_FALSE(line.empty());
  EXPECT_EQ(line.back(), '\n') << "a line ends in a newline";
  EXPECT_EQ(line.find('\n'), line.size() - 1) << "exactly one newline, at the end";
  return json::parse(line);
}

// ---------------------------------------------------------------- encoding

TEST(TelemetryJson, HasEveryRequiredFieldWithTheRightType) {
  const json j = parse_line(encode_telemetry_line(typical_sample(), 77, kTiming));
  ASSERT_TRUE(j.is_object());

  const std::vector<std::string> unsigned_fields = {"v", "seq", "cycle"};
  const std::vector<std::string> number_fields = {
      "t_s",       "wall_s", "level_m",   "level_delayed_m", "setpoint_m",    "u_nom_m3_s",   "u_add_m3_s",
      "u_m3_s",    "flow_m3_s", "v_m2",   "vdot_m2_s",       "u_active_m3_s", "prediction_m", "delta_hat_m_s",
      "sensor_age_ms"};
  for (const auto& k : unsigned_fields) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k].is_number_unsigned()) << k;
  }
  for (const auto& k : number_fields) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k].is_number()) << k << " = " << j[k];
  }
  for (const char* k : {"state", "mode", "law"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k].is_string()) << k;
  }
  ASSERT_TRUE(j.contains("faults"));
  EXPECT_TRUE(j["faults"].is_array());
  ASSERT_TRUE(j.contains("rt"));
  EXPECT_TRUE(j["rt"].is_boolean());
  ASSERT_TRUE(j.contains("fault"));
  EXPECT_TRUE(j["fault"].at("detected").is_boolean());
  for (const char* k : {"since_s", "lost_flow_m3_s", "alpha_apparent"}) {
    EXPECT_TRUE(j["fault"].at(k).is_null()) << k << ": no estimate while no fault is detected";
  }

  ASSERT_TRUE(j.contains("driver"));
  const json& d = j["driver"];
  ASSERT_TRUE(d.is_object());
  for (const char* k : {"read", "write"}) EXPECT_TRUE(d.at(k).is_string()) << k;
  for (const char* k :
       {"samples", "commands", "tx_dropped", "rx_discarded", "io_errors", "reattaches", "error_frames"}) {
    EXPECT_TRUE(d.at(k).is_number_unsigned()) << k;
  }
  EXPECT_TRUE(d.at("bus_state").is_string());
  for (const char* k : {"rx_bound_hits", "rx_overflows", "babble_events"}) {
    EXPECT_TRUE(d.at(k).is_number_unsigned()) << k;
  }
  EXPECT_TRUE(d.at("babbling").is_boolean());
  EXPECT_TRUE(d.at("sensor_frames_hz").is_number());
  ASSERT_TRUE(d.at("e2e").is_object());
  for (const char* k : {"crc", "dlc", "repetition", "sequence", "lost_frames", "timeouts", "insertion"}) {
    EXPECT_TRUE(d["e2e"].at(k).is_number_unsigned()) << k;
  }

  ASSERT_TRUE(j.contains("timing"));
  const json& tm = j["timing"];
  ASSERT_TRUE(tm.is_object());
  for (const char* k :
       {"latency_us", "compute_us", "latency_p50_us", "latency_p99_us", "latency_max_us", "compute_p99_us"}) {
    EXPECT_TRUE(tm.at(k).is_number()) << k;
  }
  EXPECT_TRUE(tm.at("overruns").is_number_unsigned());

  // That the line holds nothing but the table's rows is telemetry_fields_test's
  // (EveryReaderGivesTheLinesValue): a new row needs no line here.

  // Values and units.
  EXPECT_EQ(j["seq"], 77U);
  EXPECT_EQ(j["cycle"], 1234U);
  EXPECT_DOUBLE_EQ(j["t_s"].get<double>(), 12.34 + 12.34);
  EXPECT_NEAR(j["wall_s"].get<double>(), 1'700'000'000.123456789, 1e-6);
  EXPECT_EQ(j["state"], "running");
  EXPECT_EQ(j["mode"], "ftc");
  EXPECT_EQ(j["law"], "ok");
  EXPECT_EQ(j["rt"], true);
  EXPECT_DOUBLE_EQ(j["setpoint_m"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(j["flow_m3_s"].get<double>(), 1.244e-4);
  EXPECT_DOUBLE_EQ(j["v_m2"].get<double>(), 8.45e-7);
  EXPECT_DOUBLE_EQ(j["vdot_m2_s"].get<double>(), -1.2e-8);
  EXPECT_DOUBLE_EQ(j["sensor_age_ms"].get<double>(), 3.5);
  EXPECT_EQ(d["read"], "ok");
  EXPECT_EQ(d["samples"], 1234U);
  EXPECT_EQ(d["tx_dropped"], 1U);
  EXPECT_EQ(d["reattaches"], 4U);
  EXPECT_EQ(d["rx_bound_hits"], 17U);
  EXPECT_EQ(d["rx_overflows"], 250U);
  EXPECT_EQ(d["babbling"], true);
  EXPECT_EQ(d["babble_events"], 2U);
  EXPECT_DOUBLE_EQ(d["sensor_frames_hz"].get<double>(), 9100.0);
  EXPECT_DOUBLE_EQ(tm["latency_us"].get<double>(), 42.0);
  EXPECT_DOUBLE_EQ(tm["compute_us"].get<double>(), 7.5);
  EXPECT_EQ(tm["overruns"], 2U);
  EXPECT_DOUBLE_EQ(tm["latency_p50_us"].get<double>(), 21.5);
  EXPECT_DOUBLE_EQ(tm["latency_p99_us"].get<double>(), 80.25);
  EXPECT_DOUBLE_EQ(tm["latency_max_us"].get<double>(), 140.0);
  EXPECT_DOUBLE_EQ(tm["compute_p99_us"].get<double>(), 12.0);
}

TEST(TelemetryJson, ADetectedFaultCarriesItsOnsetAndEstimate) {
  TelemetrySample s = typical_sample();
  s.mode = ControlMode::active_ftc;
  s.prediction_m = 0.4012;
  s.delta_hat_m_s = -2.1e-3;
  s.fault_detected = true;
  s.fault_since_ns = 80'250'000'000;
  s.fault_lost_flow_m3_s = 3.3e-5;
  s.fault_alpha_apparent = 0.72;
  const json j = parse_line(encode_telemetry_line(s, 9, kTiming));
  EXPECT_EQ(j["mode"], "active_ftc");
  EXPECT_DOUBLE_EQ(j["prediction_m"].get<double>(), 0.4012);
  EXPECT_DOUBLE_EQ(j["delta_hat_m_s"].get<double>(), -2.1e-3);
  EXPECT_EQ(j["fault"]["detected"], true);
  EXPECT_DOUBLE_EQ(j["fault"]["since_s"].get<double>(), 80.25) << "on the clock of t_s";
  EXPECT_DOUBLE_EQ(j["fault"]["lost_flow_m3_s"].get<double>(), 3.3e-5);
  EXPECT_DOUBLE_EQ(j["fault"]["alpha_apparent"].get<double>(), 0.72);
}

TEST(TelemetryJson, EnumStringsFollowTheSample) {
  TelemetrySample s = typical_sample();
  s.state = SafetyState::stopped;
  s.mode = ControlMode::nominal;
  s.law_status = ControlStatus::saturated_high;
  s.read_status = DriverStatus::no_new_sample;
  s.write_status = DriverStatus::unavailable;
  s.rt = false;
  json j = parse_line(encode_telemetry_line(s, 1, kTiming));
  EXPECT_EQ(j["state"], "stopped");
  EXPECT_EQ(j["mode"], "nominal");
  EXPECT_EQ(j["law"], "saturated_high");
  EXPECT_EQ(j["driver"]["read"], "no_new_sample");
  EXPECT_EQ(j["driver"]["write"], "unavailable");
  EXPECT_EQ(j["rt"], false);

  // The encoder reuses its object between lines: nothing may leak over.
  s = typical_sample();
  s.write_status = DriverStatus::io_error;
  j = parse_line(encode_telemetry_line(s, 2, kTiming));
  EXPECT_EQ(j["state"], "running");
  EXPECT_EQ(j["mode"], "ftc");
  EXPECT_EQ(j["law"], "ok");
  EXPECT_EQ(j["driver"]["read"], "ok");
  EXPECT_EQ(j["driver"]["write"], "io_error");
}

TEST(TelemetryJson, NonFiniteNumbersAreNull) {
  TelemetrySample s = typical_sample();
  s.level_m = kNaN;
  s.level_delayed_m = kInf;
  s.u_nom_m3_s = -kInf;
  s.v_m2 = kNaN;
  s.sensor_age_ms = kInf;
  const TimingSummary timing{kNaN, kInf, 5.0, -kInf};
  const std::string line = encode_telemetry_line(s, 3, timing);
  EXPECT_EQ(line.find("nan"), std::string::npos) << line;
  EXPECT_EQ(line.find("inf"), std::string::npos) << line;
  const json j = parse_line(line);
  for (const char* k : {"level_m", "level_delayed_m", "u_nom_m3_s", "v_m2", "sensor_age_ms"}) EXPECT_TRUE(j.at(k).is_null()) << k;
  EXPECT_TRUE(j["timing"]["latency_p50_us"].is_null());
  EXPECT_TRUE(j["timing"]["latency_p99_us"].is_null());
  EXPECT_TRUE(j["timing"]["compute_p99_us"].is_null());
  EXPECT_DOUBLE_EQ(j["timing"]["latency_max_us"].get<double>(), 5.0);
  // Finite neighbours are untouched.
  EXPECT_DOUBLE_EQ(j["setpoint_m"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(j["u_m3_s"].get<double>(), 1.244e-4);

  // And the next finite line has numbers again.
  const json k = parse_line(encode_telemetry_line(typical_sample(), 4, kTiming));
  EXPECT_TRUE(k["level_m"].is_number());
  EXPECT_TRUE(k["timing"]["latency_p50_us"].is_number());
}

std::vector<std::string> faults_of(const TelemetrySample& s) {
  return parse_line(encode_telemetry_line(s, 0, kTiming))["faults"].get<std::vector<std::string>>();
}

TEST(TelemetryJson, FaultsNameTheSafetyFaultAndThePlantFaults) {
  TelemetrySample s = typical_sample();
  EXPECT_TRUE(faults_of(s).empty());

  // Safety states that are faults appear; the others do not.
  for (SafetyState st : {SafetyState::sensor_timeout, SafetyState::sensor_invalid, SafetyState::sensor_nan,
                         SafetyState::high_high, SafetyState::driver_fault, SafetyState::babbling}) {
    s.state = st;
    EXPECT_EQ(faults_of(s), std::vector<std::string>{tank::control::to_string(st)});
  }
  for (SafetyState st : {SafetyState::startup, SafetyState::running, SafetyState::stopped}) {
    s.state = st;
    EXPECT_TRUE(faults_of(s).empty()) << tank::control::to_string(st);
  }

  // Every plant fault bit, by its config name.
  s.state = SafetyState::running;
  for (std::size_t i = 0; i < tank::config::kFaultTypeCount; ++i) {
    const auto t = static_cast<FaultType>(i);
    s.plant_faults = bit(t);
    EXPECT_EQ(faults_of(s), std::vector<std::string>{tank::config::to_string(t)});
  }

  // Several at once: the safety state first, then the plant faults in bit order.
  s.state = SafetyState::high_high;
  s.plant_faults = bit(FaultType::leak) | bit(FaultType::loss_of_effectiveness) | bit(FaultType::additive);
  EXPECT_EQ(faults_of(s), (std::vector<std::string>{to_string(SafetyState::high_high),
                                                    to_string(FaultType::loss_of_effectiveness),
                                                    to_string(FaultType::leak), to_string(FaultType::additive)}));

  // The safety state sensor_nan caused by the plant fault sensor_nan: once.
  s.state = SafetyState::sensor_nan;
  s.plant_faults = bit(FaultType::sensor_nan) | bit(FaultType::leak);
  EXPECT_EQ(faults_of(s), (std::vector<std::string>{"sensor_nan", "leak"}));

  // Bits above the known fault types are ignored.
  s.state = SafetyState::running;
  s.plant_faults = static_cast<tank::drivers::FaultMask>(0xC0U | bit(FaultType::sensor_silence));
  EXPECT_EQ(faults_of(s), std::vector<std::string>{"sensor_silence"});

  // Cleared on the next line.
  EXPECT_TRUE(faults_of(typical_sample()).empty());
}

// ------------------------------------------------------------------ schema


// Runs config/telemetry.schema.json over `lines` with python3-jsonschema in
// one process. Returns, per line, "" when valid or the first error; throws
// (failing the test) when the validator itself cannot run. `strict` sets
// additionalProperties to false on every object of the schema first: the
// shipped schema lets new fields in (its versioning policy), the strict one
// proves that the encoder writes no field the schema does not describe.
std::vector<std::string> schema_errors(const TempDir& dir, const std::vector<std::string>& lines, bool strict = false) {
  const std::string lines_path = dir.file("lines.ndjson");
  const std::string script_path = dir.file("validate.py");
  const std::string out_path = dir.file("validate.out");
  {
    std::ofstream f(lines_path, std::ios::binary);
    for (const auto& l : lines) f << l;
  }
  {
    std::ofstream f(script_path);
    f << "import json, sys\n"
         "import jsonschema\n"
         "schema = json.load(open(sys.argv[1]))\n"
         "def close(node):\n"
         "    if isinstance(node, dict):\n"
         "        if 'additionalProperties' in node:\n"
         "            node['additionalProperties'] = False\n"
         "        for v in node.values(): close(v)\n"
         "    elif isinstance(node, list):\n"
         "        for v in node: close(v)\n"
         "if sys.argv[3] == 'strict': close(schema)\n"
         "cls = jsonschema.validators.validator_for(schema)\n"
         "cls.check_schema(schema)\n"
         "v = cls(schema)\n"
         "for line in open(sys.argv[2]):\n"
         "    errs = sorted(v.iter_errors(json.loads(line)), key=lambda e: list(e.absolute_path))\n"
         "    if errs:\n"
         "        e = errs[0]\n"
         "        print('INVALID %s at %s' % (e.message.replace('\\n', ' '), list(e.absolute_path)))\n"
         "    else:\n"
         "        print('VALID')\n"
         "print('DONE')\n";
  }
  const std::string cmd = "/usr/bin/python3 '" + script_path + "' '" TANK_SOURCE_DIR
                          "/config/telemetry.schema.json' '" + lines_path + "' " + (strict ? "strict" : "shipped") +
                          " >'" + out_path + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream out(out_path);
  std::vector<std::string> results;
  std::string all;
  bool done = false;
  for (std::string l; std::getline(out, l);) {
    all += l + "\n";
    if (l == "DONE") {
      done = true;
    } else if (l.rfind("VALID", 0) == 0) {
      results.emplace_back();
    } else if (l.rfind("INVALID ", 0) == 0) {
      results.push_back(l.substr(8));
    }
  }
  if (rc != 0 || !done || results.size() != lines.size()) {
    throw std::runtime_error("the schema validator (/usr/bin/python3 with python3-jsonschema) did not run: exit " +
                             std::to_string(rc) + "\n" + all);
  }
  return results;
}

std::vector<std::string> varied_lines() {
  std::vector<std::string> lines;
  std::uint64_t seq = 0;
  const SafetyState states[] = {SafetyState::startup,        SafetyState::running,    SafetyState::sensor_timeout,
                                SafetyState::sensor_invalid, SafetyState::sensor_nan, SafetyState::high_high,
                                SafetyState::stopped,        SafetyState::driver_fault, SafetyState::babbling};
  const ControlStatus laws[] = {ControlStatus::ok, ControlStatus::saturated_low, ControlStatus::saturated_high,
                                ControlStatus::non_finite_input, ControlStatus::non_finite_output};
  const DriverStatus drv[] = {DriverStatus::ok, DriverStatus::no_new_sample, DriverStatus::unavailable,
                              DriverStatus::io_error};
  for (std::size_t i = 0; i < 40; ++i) {
    TelemetrySample s = typical_sample(i);
    s.state = states[i % 9];
    s.bus.babbling = i % 9 == 8;
    s.bus.sensor_frames_hz = i % 6 == 0 ? kNaN : 100.0 * static_cast<double>(i);
    s.mode = i % 2 == 0 ? ControlMode::ftc : ControlMode::nominal;
    s.law_status = laws[i % 5];
    s.read_status = drv[i % 4];
    s.write_status = drv[(i + 1) % 4];
    s.rt = i % 3 == 0;
    s.plant_faults = static_cast<tank::drivers::FaultMask>(i * 7U % 64U);
    if (i % 4 == 1) {
      s.level_m = kNaN;
      s.v_m2 = kInf;
    }
    lines.push_back(encode_telemetry_line(s, seq++, i % 5 == 0 ? TimingSummary{kNaN, kNaN, kNaN, kNaN} : kTiming));
  }
  TelemetrySample big = typical_sample(std::numeric_limits<std::uint64_t>::max());
  big.overruns = std::numeric_limits<std::uint64_t>::max();
  lines.push_back(encode_telemetry_line(big, std::numeric_limits<std::uint64_t>::max(), kTiming));
  lines.push_back(encode_telemetry_line(TelemetrySample{}, 0, TimingSummary{}));  // all defaults
  return lines;
}

TEST(TelemetrySchema, RealLinesValidate) {
  TempDir dir;
  const auto lines = varied_lines();
  for (const bool strict : {false, true}) {
    const auto errors = schema_errors(dir, lines, strict);
    ASSERT_EQ(errors.size(), lines.size());
    for (std::size_t i = 0; i < lines.size(); ++i) {
      EXPECT_EQ(errors[i], "") << "config/telemetry.schema.json " << (strict ? "(strict: no undescribed field) " : "")
                               << "rejects the encoder's line " << i << ":\n"
                               << lines[i];
    }
  }
}

TEST(TelemetrySchema, VersionIsInEveryLineAndInTheSchemasId) {
  std::ifstream in(TANK_SOURCE_DIR "/config/telemetry.schema.json");
  const json schema = json::parse(in);
  EXPECT_EQ(schema["properties"]["v"]["const"], tank::ipc::kTelemetrySchemaVersion);
  const std::string id = schema["$id"].get<std::string>();
  EXPECT_NE(id.find("-v" + std::to_string(tank::ipc::kTelemetrySchemaVersion) + ".schema.json"), std::string::npos)
      << id;
  for (const auto& line : varied_lines()) {
    const json j = json::parse(line);
    EXPECT_EQ(j["v"], tank::ipc::kTelemetrySchemaVersion) << line;
    EXPECT_EQ(nlohmann::ordered_json::parse(line).begin().key(), "v") << "v comes first: " << line;
  }
}

TEST(TelemetrySchema, NewFieldsAreAllowedButKnownFieldsStayPinned) {
  // The versioning policy: a reader validating with the shipped schema keeps
  // working when a later tankd adds fields, at any level; the strict variant
  // (the project's own check) rejects them.
  TempDir dir;
  const json good = json::parse(encode_telemetry_line(typical_sample(), 5, kTiming));
  json top = good;
  top["a_new_field"] = 1;
  json nested = good;
  nested["driver"]["babble_frames"] = 3;
  nested["driver"]["e2e"]["new_class"] = 0;
  nested["timing"]["new_timing"] = 1.5;
  json retyped = good;
  retyped["driver"]["samples"] = "many";
  const std::vector<std::string> lines{top.dump() + "\n", nested.dump() + "\n", retyped.dump() + "\n"};
  const auto shipped = schema_errors(dir, lines, false);
  const auto strict = schema_errors(dir, lines, true);
  EXPECT_EQ(shipped[0], "") << "a new top-level field must be allowed";
  EXPECT_EQ(shipped[1], "") << "new nested fields must be allowed";
  EXPECT_NE(shipped[2], "") << "a known field with another type must be rejected";
  EXPECT_NE(strict[0], "");
  EXPECT_NE(strict[1], "");
}

TEST(TelemetrySchema, FaultNamesAreTheFaultStatesAndTheFaultTable) {
  // The schema's `faults` enum is generated from the field table's names; it
  // must name exactly what the encoder can write: the safety states that are
  // faults and every fault type of the fault table.
  std::ifstream in(TANK_SOURCE_DIR "/config/telemetry.schema.json");
  const json schema = json::parse(in);
  std::set<std::string> in_schema;
  for (const auto& n : schema["properties"]["faults"]["items"]["enum"]) in_schema.insert(n.get<std::string>());
  std::set<std::string> written;
  for (std::size_t s = 0; s < tank::control::kSafetyStateCount; ++s) {
    const auto state = static_cast<tank::control::SafetyState>(s);
    if (tank::ipc::is_fault_state(state)) written.insert(tank::control::to_string(state));
  }
  for (const auto& f : tank::config::fault_types()) written.insert(std::string(f.name));
  EXPECT_EQ(in_schema, written);
}

TEST(TelemetrySchema, BrokenLinesAreRejected) {
  TempDir dir;
  const json good = json::parse(encode_telemetry_line(typical_sample(), 5, kTiming));
  std::vector<std::pair<std::string, json>> broken;
  auto add = [&](const char* what, auto&& change) {
    json j = good;
    change(j);
    broken.emplace_back(what, std::move(j));
  };
  add("missing seq", [](json& j) { j.erase("seq"); });
  add("missing faults", [](json& j) { j.erase("faults"); });
  add("unknown state", [](json& j) { j["state"] = "on_fire"; });
  add("unknown mode", [](json& j) { j["mode"] = "manual"; });
  add("another version", [](json& j) { j["v"] = 1; });
  add("missing v", [](json& j) { j.erase("v"); });
  add("level_m as a string", [](json& j) { j["level_m"] = "0.4"; });
  add("negative seq", [](json& j) { j["seq"] = -1; });
  add("fractional cycle", [](json& j) { j["cycle"] = 1.5; });
  add("rt as a number", [](json& j) { j["rt"] = 1; });
  add("unknown fault", [](json& j) { j["faults"] = json::array({"gremlins"}); });
  add("missing timing.latency_p99_us", [](json& j) { j["timing"].erase("latency_p99_us"); });
  add("unknown driver status", [](json& j) { j["driver"]["read"] = "great"; });
  add("driver.e2e.crc as a string", [](json& j) { j["driver"]["e2e"]["crc"] = "0"; });
  add("missing driver.babbling", [](json& j) { j["driver"].erase("babbling"); });
  add("driver.babbling as a number", [](json& j) { j["driver"]["babbling"] = 1; });
  add("negative driver.rx_bound_hits", [](json& j) { j["driver"]["rx_bound_hits"] = -1; });

  std::vector<std::string> lines{good.dump() + "\n"};
  for (const auto& [what, j] : broken) lines.push_back(j.dump() + "\n");
  const auto errors = schema_errors(dir, lines);
  ASSERT_EQ(errors.size(), lines.size());
  EXPECT_EQ(errors[0], "") << "the unbroken line must pass";
  for (std::size_t i = 0; i < broken.size(); ++i) {
    EXPECT_NE(errors[i + 1], "") << broken[i].first << ": the schema must reject it:\n" << lines[i + 1];
  }
  EXPECT_NE(errors[1].find("'seq' is a required property"), std::string::npos) << errors[1];
}

}  // namespace
