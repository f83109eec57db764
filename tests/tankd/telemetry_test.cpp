// Telemetry: the line format (fields, types, nulls, faults, the JSON Schema)
// and the telemetry socket server (many clients, slow and hostile ones,
// limits), over real AF_UNIX sockets in a temporary folder.
#include <gtest/gtest.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <nlohmann/json.hpp>
#include <string>
#include <stdexcept>
#include <system_error>
#include <utility>
#include <vector>

#include "tank/config/fault_table.hpp"
#include "tank/daemon/rt_types.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "tank/daemon/telemetry_server.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "temp_dir.hpp"

namespace {

using nlohmann::json;
using tank::control::ControlMode;
using tank::control::ControlStatus;
using tank::control::SafetyState;
using tank::ipc::encode_telemetry_line;
using tank::sys::Fd;
using tank::test::TempDir;
using tank::daemon::TelemetrySample;
using tank::daemon::TelemetryServer;
using tank::ipc::TimingSummary;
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
  s.x_m = 0.3987 + 1e-4 * std::sin(static_cast<double>(cycle));
  s.xd_m = 0.3981;
  s.xref_m = 0.4;
  s.u_nom = 1.21e-4;
  s.u_add = 3.4e-6;
  s.u = 1.244e-4;
  s.flow_m3_s = 1.244e-4;
  s.v = 8.45e-7;
  s.vdot = -1.2e-8;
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
  const std::vector<std::string> number_fields = {"t", "wall", "x",        "xd", "xref",      "u_nom",        "u_add",
                                                  "u", "flow", "V",        "Vdot", "u_active", "P", "delta_hat",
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
  EXPECT_EQ(j["fault"].size(), 4U);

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
  EXPECT_EQ(d["e2e"].size(), 7U);
  EXPECT_EQ(d.size(), 16U);

  ASSERT_TRUE(j.contains("timing"));
  const json& tm = j["timing"];
  ASSERT_TRUE(tm.is_object());
  for (const char* k :
       {"latency_us", "compute_us", "latency_p50_us", "latency_p99_us", "latency_max_us", "compute_p99_us"}) {
    EXPECT_TRUE(tm.at(k).is_number()) << k;
  }
  EXPECT_TRUE(tm.at("overruns").is_number_unsigned());
  EXPECT_EQ(tm.size(), 7U);

  EXPECT_EQ(j.size(), unsigned_fields.size() + number_fields.size() + 3 + 3 + 2) << j.dump();

  // Values and units.
  EXPECT_EQ(j["seq"], 77U);
  EXPECT_EQ(j["cycle"], 1234U);
  EXPECT_DOUBLE_EQ(j["t"].get<double>(), 12.34 + 12.34);
  EXPECT_NEAR(j["wall"].get<double>(), 1'700'000'000.123456789, 1e-6);
  EXPECT_EQ(j["state"], "running");
  EXPECT_EQ(j["mode"], "ftc");
  EXPECT_EQ(j["law"], "ok");
  EXPECT_EQ(j["rt"], true);
  EXPECT_DOUBLE_EQ(j["xref"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(j["flow"].get<double>(), 1.244e-4);
  EXPECT_DOUBLE_EQ(j["V"].get<double>(), 8.45e-7);
  EXPECT_DOUBLE_EQ(j["Vdot"].get<double>(), -1.2e-8);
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
  s.fault_rate_m_s = -2.1e-3;
  s.fault_detected = true;
  s.fault_since_ns = 80'250'000'000;
  s.fault_flow_m3_s = 3.3e-5;
  s.fault_loe = 0.28;
  const json j = parse_line(encode_telemetry_line(s, 9, kTiming));
  EXPECT_EQ(j["mode"], "active_ftc");
  EXPECT_DOUBLE_EQ(j["P"].get<double>(), 0.4012);
  EXPECT_DOUBLE_EQ(j["delta_hat"].get<double>(), -2.1e-3);
  EXPECT_EQ(j["fault"]["detected"], true);
  EXPECT_DOUBLE_EQ(j["fault"]["since_s"].get<double>(), 80.25) << "on the clock of t";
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
  s.x_m = kNaN;
  s.xd_m = kInf;
  s.u_nom = -kInf;
  s.v = kNaN;
  s.sensor_age_ms = kInf;
  const TimingSummary timing{kNaN, kInf, 5.0, -kInf};
  const std::string line = encode_telemetry_line(s, 3, timing);
  EXPECT_EQ(line.find("nan"), std::string::npos) << line;
  EXPECT_EQ(line.find("inf"), std::string::npos) << line;
  const json j = parse_line(line);
  for (const char* k : {"x", "xd", "u_nom", "V", "sensor_age_ms"}) EXPECT_TRUE(j.at(k).is_null()) << k;
  EXPECT_TRUE(j["timing"]["latency_p50_us"].is_null());
  EXPECT_TRUE(j["timing"]["latency_p99_us"].is_null());
  EXPECT_TRUE(j["timing"]["compute_p99_us"].is_null());
  EXPECT_DOUBLE_EQ(j["timing"]["latency_max_us"].get<double>(), 5.0);
  // Finite neighbours are untouched.
  EXPECT_DOUBLE_EQ(j["xref"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(j["u"].get<double>(), 1.244e-4);

  // And the next finite line has numbers again.
  const json k = parse_line(encode_telemetry_line(typical_sample(), 4, kTiming));
  EXPECT_TRUE(k["x"].is_number());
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
  EXPECT_EQ(faults_of(s), (std::vector<std::string>{"high_high", "loss_of_effectiveness", "leak", "additive"}));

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
      s.x_m = kNaN;
      s.v = kInf;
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
  // The schema's `faults` enum is kept by hand; it must name exactly what the
  // encoder can write: the safety states that are faults and every fault type
  // of the fault table (a new type added there fails here until the schema has it).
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
  add("another version", [](json& j) { j["v"] = 2; });
  add("missing v", [](json& j) { j.erase("v"); });
  add("x as a string", [](json& j) { j["x"] = "0.4"; });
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

// ------------------------------------------------------------------ server

class Epoll {
 public:
  Epoll() : fd_(::epoll_create1(EPOLL_CLOEXEC)) {
    if (!fd_) throw std::system_error(errno, std::generic_category(), "epoll_create1");
  }
  int get() const { return fd_.get(); }

  // One epoll_wait; every event goes to the server. Returns the event count.
  int pump(TelemetryServer& server, int timeout_ms = 0) {
    epoll_event evs[64];
    const int n = ::epoll_wait(fd_.get(), evs, 64, timeout_ms);
    // An fd may be gone already (removed earlier in the batch): ignored.
    for (int i = 0; i < n; ++i) server.handle_event(evs[i].data.fd, evs[i].events);
    return n;
  }

 private:
  Fd fd_;
};

Fd connect_client(const std::string& path) {
  Fd fd = tank::ipc::connect_unix(path);
  tank::ipc::set_nonblocking(fd.get());
  return fd;
}

// Reads everything available now. Returns false at end of stream.
bool drain(int fd, std::string& acc) {
  char buf[65536];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      acc.append(buf, static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0) return false;
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return true;
    return false;  // ECONNRESET
  }
}

// A reading client: checks that the seqs it sees are 0, 1, 2, ... exactly.
struct Reader {
  Fd fd;
  std::string acc;
  std::uint64_t next_seq{0};
  std::uint64_t bytes{0};
  std::size_t lines{0};
  std::size_t bad{0};  // out-of-order seqs or unparsable lines
  bool eof{false};

  void poll() {
    if (eof) return;
    const std::size_t before = acc.size();
    eof = !drain(fd.get(), acc);
    bytes += acc.size() - before;
    std::size_t start = 0;
    for (std::size_t nl = acc.find('\n'); nl != std::string::npos; nl = acc.find('\n', start)) {
      const json j = json::parse(acc.begin() + static_cast<std::ptrdiff_t>(start),
                                 acc.begin() + static_cast<std::ptrdiff_t>(nl), nullptr, false);
      if (j.is_discarded() || !j.contains("seq") || j["seq"] != next_seq) {
        ++bad;
        if (bad < 5) ADD_FAILURE() << "expected seq " << next_seq << ", got " << acc.substr(start, 80);
      }
      next_seq = (j.is_object() && j.contains("seq") ? j["seq"].get<std::uint64_t>() : next_seq) + 1;
      ++lines;
      start = nl + 1;
    }
    acc.erase(0, start);
  }
};

TEST(TelemetryServer, TwentyClientsSlowAndHostileOnesDoNotDisturbTheReaders) {
  TempDir dir;
  Epoll ep;
  constexpr std::size_t kCap = 256 * 1024;
  const std::string path = dir.file("telemetry.sock");
  TelemetryServer server(ep.get(), path, 0664, 64, kCap);

  constexpr std::size_t kClients = 20;
  constexpr std::size_t kNonReader = 0;
  constexpr std::size_t kGarbage = 1;
  std::vector<Reader> clients(kClients);
  for (auto& c : clients) c.fd = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < kClients; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, kClients);
  // Connections are accepted in the order they were made, and the server
  // lists its clients in accept order: its fd for our client 0 is the first.
  const int non_reader_server_fd = server.clients().at(0).fd;

  // Clients 2..5 read in bursts: they stop for 300 lines at a time, longer
  // than the kernel's socket buffer holds, so the server's own buffer and the
  // EPOLLOUT path carry them. The others read after every line.
  auto bursty = [](std::size_t idx) { return idx >= 2 && idx <= 5; };

  constexpr std::uint64_t kLines = 5000;
  std::size_t line_bytes_max = 0;
  std::size_t non_reader_max_pending = 0;
  bool non_reader_seen_full = false;
  std::string garbage(512, '\0');
  for (std::size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>(i * 37 + 11);

  for (std::uint64_t seq = 0; seq < kLines; ++seq) {
    const std::string line = encode_telemetry_line(typical_sample(seq), seq, kTiming);
    line_bytes_max = std::max(line_bytes_max, line.size());
    server.publish(line);

    // The hostile client: garbage, all the time (and it reads too).
    (void)::send(clients[kGarbage].fd.get(), garbage.data(), garbage.size(), MSG_DONTWAIT | MSG_NOSIGNAL);

    ep.pump(server);
    for (std::size_t idx = 0; idx < kClients; ++idx) {
      if (idx == kNonReader) continue;
      if (bursty(idx) && (seq / 300) % 2 == 1) continue;
      clients[idx].poll();
    }
    // Memory stays bounded: no client's buffer ever exceeds the cap.
    for (const auto& info : server.clients()) {
      ASSERT_LE(info.pending_bytes, kCap);
      if (info.fd == non_reader_server_fd) {
        non_reader_max_pending = std::max(non_reader_max_pending, info.pending_bytes);
        if (info.lines_lost > 0) non_reader_seen_full = true;
      }
    }
  }
  // Let everyone catch up (bounded number of rounds, not a timing assertion).
  for (int round = 0; round < 2000; ++round) {
    bool done = true;
    for (std::size_t idx = 0; idx < kClients; ++idx) {
      if (idx == kNonReader) continue;
      clients[idx].poll();
      done = done && clients[idx].next_seq == kLines;
    }
    if (done) break;
    ep.pump(server, 1);
  }

  const auto st = server.stats();
  for (std::size_t idx = 0; idx < kClients; ++idx) {
    if (idx == kNonReader) continue;
    EXPECT_EQ(clients[idx].lines, kLines) << "client " << idx;
    EXPECT_EQ(clients[idx].next_seq, kLines) << "client " << idx;
    EXPECT_EQ(clients[idx].bad, 0U) << "client " << idx;
    EXPECT_FALSE(clients[idx].eof) << "client " << idx;
  }
  for (const auto& info : server.clients()) {
    EXPECT_EQ(info.lines_lost, 0U) << "a reading client lost lines (fd " << info.fd << ")";
    EXPECT_EQ(info.lines_sent, kLines);
  }

  // The non-reader filled its buffer, lost lines and was disconnected.
  EXPECT_TRUE(non_reader_seen_full);
  EXPECT_EQ(st.clients_dropped, 1U);
  EXPECT_EQ(st.clients, kClients - 1);
  EXPECT_GE(st.lines_lost, 1U);
  EXPECT_GT(non_reader_max_pending, kCap - line_bytes_max) << "its buffer should have filled up";
  EXPECT_LE(non_reader_max_pending, kCap);
  EXPECT_LE(st.max_client_pending_bytes, kCap);
  // Bursty readers did need the server's buffer.
  EXPECT_GT(st.max_client_pending_bytes, 0U);

  // What the non-reader got before being dropped is whole, increasing lines,
  // then the end of the stream.
  Reader& nr = clients[kNonReader];
  std::string acc;
  for (int i = 0; i < 100 && drain(nr.fd.get(), acc); ++i) {
  }
  ASSERT_FALSE(drain(nr.fd.get(), acc)) << "the dropped client's stream must end";
  ASSERT_FALSE(acc.empty());
  EXPECT_EQ(acc.back(), '\n') << "the stream ends with a whole line";
  std::int64_t last = -1;
  std::size_t nr_lines = 0;
  std::size_t start = 0;
  for (std::size_t nl = acc.find('\n'); nl != std::string::npos; nl = acc.find('\n', start)) {
    const json j = json::parse(acc.substr(start, nl - start));
    const auto s = j.at("seq").get<std::int64_t>();
    EXPECT_GT(s, last);
    last = s;
    ++nr_lines;
    start = nl + 1;
  }
  EXPECT_GT(nr_lines, 0U);
  EXPECT_LT(nr_lines, kLines);

  // The garbage was read and thrown away.
  EXPECT_GT(st.input_bytes_discarded, 0U);
  EXPECT_EQ(st.lines_published, kLines);
  std::uint64_t received = 0;
  for (std::size_t idx = 0; idx < kClients; ++idx) received += idx == kNonReader ? acc.size() : clients[idx].bytes;
  EXPECT_EQ(st.bytes_sent, received) << "every byte sent reached a client";
}

TEST(TelemetryServer, MaxClientsIsEnforced) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  TelemetryServer server(ep.get(), path, 0664, 3, 64 * 1024);

  std::vector<Fd> fds;
  for (int i = 0; i < 5; ++i) fds.push_back(connect_client(path));
  for (int i = 0; i < 100 && server.stats().clients_refused < 2; ++i) ep.pump(server, 10);
  auto st = server.stats();
  EXPECT_EQ(st.clients, 3U);
  EXPECT_EQ(st.clients_accepted, 3U);
  EXPECT_EQ(st.clients_refused, 2U);

  // Connections are accepted in order: the last two were refused, told why,
  // and closed; the first three get telemetry.
  server.publish("{\"seq\":0}\n");
  for (int i = 0; i < 5; ++i) {
    std::string acc;
    bool open = true;
    for (int k = 0; k < 100 && open; ++k) {
      open = drain(fds[static_cast<std::size_t>(i)].get(), acc);
      if (i < 3 && !acc.empty()) break;
      if (open) ::usleep(1000);
    }
    if (i < 3) {
      EXPECT_TRUE(open) << i;
      EXPECT_EQ(acc, "{\"seq\":0}\n") << i;
    } else {
      EXPECT_FALSE(open) << i;
      EXPECT_NE(acc.find("too many telemetry clients"), std::string::npos) << acc;
    }
  }

  // A slot freed is a slot available again.
  fds[0].reset();
  for (int i = 0; i < 100 && server.stats().clients > 2; ++i) ep.pump(server, 10);
  EXPECT_EQ(server.stats().clients, 2U);
  fds.push_back(connect_client(path));
  for (int i = 0; i < 100 && server.stats().clients < 3; ++i) ep.pump(server, 10);
  st = server.stats();
  EXPECT_EQ(st.clients, 3U);
  EXPECT_EQ(st.clients_refused, 2U);
  EXPECT_EQ(st.clients_closed, 1U);
}

// Fixed-size lines, so whether one fits does not depend on its length.
std::string fixed_line(std::uint64_t seq) {
  std::string s = "{\"seq\":" + std::to_string(seq) + ",\"pad\":\"";
  s.append(400 - s.size() - 3, 'x');
  s += "\"}\n";
  return s;
}

TEST(TelemetryServer, NonReaderIsDroppedAfterAHundredLostLinesInARow) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  std::int64_t now = 0;  // the clock never moves: only the count rule can fire
  TelemetryServer server(ep.get(), path, 0664, 8, 8 * 1024, [&now] { return now; });
  Fd client = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 1U);

  std::uint64_t seq = 0;
  for (; seq < 100000 && server.stats().clients == 1; ++seq) {
    server.publish(fixed_line(seq));
    const auto infos = server.clients();
    if (!infos.empty()) {
      ASSERT_LE(infos[0].pending_bytes, 8U * 1024U);
    }
  }
  const auto st = server.stats();
  EXPECT_EQ(st.clients, 0U);
  EXPECT_EQ(st.clients_dropped, 1U);
  EXPECT_EQ(st.lines_lost, TelemetryServer::kMaxLostInARow);
  EXPECT_LE(st.max_client_pending_bytes, 8U * 1024U);
  EXPECT_GT(st.max_client_pending_bytes, 8U * 1024U - 400U);
}

TEST(TelemetryServer, ClientWithoutRoomForTwoSecondsIsDropped) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  std::int64_t now = 1'000'000'000;
  TelemetryServer server(ep.get(), path, 0664, 8, 8 * 1024, [&now] { return now; });
  Fd client = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 1U);

  std::uint64_t seq = 0;
  while (seq < 100000 && server.stats().lines_lost == 0) server.publish(fixed_line(seq++));
  ASSERT_EQ(server.stats().lines_lost, 1U);

  now += 1'900'000'000;  // still within 2 s of the first loss
  server.publish(fixed_line(seq++));
  EXPECT_EQ(server.stats().clients, 1U);
  EXPECT_EQ(server.stats().lines_lost, 2U);

  now += 200'000'000;  // 2.1 s without room
  server.publish(fixed_line(seq++));
  const auto st = server.stats();
  EXPECT_EQ(st.clients, 0U);
  EXPECT_EQ(st.clients_dropped, 1U);
  EXPECT_EQ(st.lines_lost, 3U);
}

TEST(TelemetryServer, ClientThatCatchesUpStartsAFreshCount) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  std::int64_t now = 0;
  TelemetryServer server(ep.get(), path, 0664, 8, 8 * 1024, [&now] { return now; });
  Reader r;
  r.fd = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 1U);

  // Three rounds of 60 lost lines each (never 100 in a row), reading in between.
  std::uint64_t seq = 0;
  std::uint64_t lost_before = 0;
  for (int round = 0; round < 3; ++round) {
    while (server.stats().lines_lost == lost_before) server.publish(fixed_line(seq++));
    for (int k = 1; k < 60; ++k) server.publish(fixed_line(seq++));
    EXPECT_EQ(server.stats().lines_lost, lost_before + 60);
    lost_before = server.stats().lines_lost;
    now += 1'000'000'000;
    // Read everything: the server flushes on EPOLLOUT.
    for (int k = 0; k < 200; ++k) {
      r.acc.clear();
      (void)drain(r.fd.get(), r.acc);
      ep.pump(server, 1);
      const auto infos = server.clients();
      if (!infos.empty() && infos[0].pending_bytes == 0 && k > 5) break;
    }
    server.publish(fixed_line(seq++));  // fits: ends the run of losses
    ASSERT_EQ(server.stats().clients, 1U);
    EXPECT_EQ(server.clients()[0].lost_in_a_row, 0U);
  }
  EXPECT_EQ(server.stats().clients_dropped, 0U);
}

TEST(TelemetryServer, BatchesAreSentWholeToReadersAndKeptOrLostLineByLineForOthers) {
  // GIVEN an 8 KiB buffer per client, a reader and a non-reader, and
  // batches of 7 lines (2800 bytes) published at once
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  std::int64_t now = 0;  // the clock never moves: only the count rule can drop
  TelemetryServer server(ep.get(), path, 0664, 8, 8 * 1024, [&now] { return now; });
  Reader reader;
  reader.fd = connect_client(path);
  Fd non_reader = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 2; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 2U);
  const int non_reader_server_fd = server.clients().at(1).fd;

  constexpr int kBatch = 7;
  std::uint64_t seq = 0;
  std::uint64_t batches = 0;
  std::uint64_t non_reader_lost = 0;
  std::uint64_t non_reader_sent = 0;  // lines it was given (sent, or buffered when it was dropped)
  bool saw_partial_batch = false;     // a batch of which the non-reader kept some lines and lost others
  while (batches < 2000 && server.stats().clients_dropped == 0) {
    std::string lines;
    for (int k = 0; k < kBatch; ++k) lines += fixed_line(seq++);
    server.publish(lines);
    ++batches;
    for (const auto& info : server.clients()) {
      ASSERT_LE(info.pending_bytes, 8U * 1024U);
      if (info.fd != non_reader_server_fd) continue;
      const std::uint64_t lost_now = info.lines_lost - non_reader_lost;
      if (lost_now > 0 && lost_now < kBatch) saw_partial_batch = true;
      non_reader_lost = info.lines_lost;
      non_reader_sent = info.lines_sent;
    }
    for (int k = 0; k < 20 && reader.next_seq < seq && !reader.eof; ++k) {
      reader.poll();
      ep.pump(server, 1);
    }
  }

  // THEN the reader got every line, in order; the non-reader lost lines one
  // by one (part of a batch at a time) and was dropped after 100 in a row
  const auto st = server.stats();
  EXPECT_EQ(st.lines_published, batches * kBatch);
  EXPECT_EQ(reader.next_seq, seq);
  EXPECT_EQ(reader.lines, seq);
  EXPECT_EQ(reader.bad, 0U);
  EXPECT_FALSE(reader.eof);
  EXPECT_EQ(st.clients_dropped, 1U);
  EXPECT_EQ(st.lines_lost, TelemetryServer::kMaxLostInARow);
  EXPECT_TRUE(saw_partial_batch);
  EXPECT_GT(st.max_client_pending_bytes, 8U * 1024U - 400U);
  ASSERT_EQ(server.clients().size(), 1U);
  EXPECT_EQ(server.clients()[0].lines_lost, 0U);
  EXPECT_EQ(server.clients()[0].lines_sent, seq);

  // What the non-reader got is whole lines 0, 1, 2, ... without a gap, then the end.
  std::string acc;
  for (int i = 0; i < 100 && drain(non_reader.get(), acc); ++i) {
  }
  ASSERT_FALSE(acc.empty());
  EXPECT_EQ(acc.back(), '\n');
  std::uint64_t expect = 0;
  for (std::size_t start = 0, nl = acc.find('\n'); nl != std::string::npos;
       start = nl + 1, nl = acc.find('\n', start)) {
    EXPECT_EQ(json::parse(acc.substr(start, nl - start)).at("seq").get<std::uint64_t>(), expect);
    ++expect;
  }
  // Every line up to the drop was given to it or lost; the drop came within
  // the last batch; what it was given and did not receive was in its buffer.
  ASSERT_LE(non_reader_sent + TelemetryServer::kMaxLostInARow, seq);
  EXPECT_LT(seq - (non_reader_sent + TelemetryServer::kMaxLostInARow), static_cast<std::uint64_t>(kBatch));
  EXPECT_LE(expect, non_reader_sent);
  EXPECT_LE((non_reader_sent - expect) * 400, 8U * 1024U);
  std::uint64_t received = acc.size() + reader.bytes;
  EXPECT_EQ(st.bytes_sent, received);
}

TEST(TelemetryServer, HalfClosedClientStillReceivesAndHangUpRemovesIt) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  TelemetryServer server(ep.get(), path, 0664, 8, 64 * 1024);
  Fd client = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 1U);

  // `socat`-style: the client is done sending but still listens.
  ASSERT_EQ(::send(client.get(), "hello\n", 6, MSG_NOSIGNAL), 6);
  ASSERT_EQ(::shutdown(client.get(), SHUT_WR), 0);
  for (int i = 0; i < 10; ++i) ep.pump(server, 5);
  EXPECT_EQ(server.stats().clients, 1U);
  EXPECT_EQ(server.stats().input_bytes_discarded, 6U);

  server.publish("{\"seq\":0}\n");
  std::string acc;
  for (int i = 0; i < 100 && acc.empty(); ++i) {
    ASSERT_TRUE(drain(client.get(), acc));
    if (acc.empty()) ::usleep(1000);
  }
  EXPECT_EQ(acc, "{\"seq\":0}\n");

  client.reset();
  for (int i = 0; i < 100 && server.stats().clients > 0; ++i) ep.pump(server, 10);
  EXPECT_EQ(server.stats().clients, 0U);
  EXPECT_EQ(server.stats().clients_closed, 1U);
  EXPECT_EQ(server.stats().clients_dropped, 0U);
  server.publish("{\"seq\":1}\n");  // nobody there: fine
  EXPECT_EQ(server.stats().lines_published, 2U);
}

TEST(TelemetryServer, OutOfFdsPausesListeningInsteadOfSpinning) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  TelemetryServer server(ep.get(), path, 0664, 8, 64 * 1024);

  // Leave exactly one free descriptor: the lowest free one.
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved), 0);
  const int probe = ::dup(0);
  ASSERT_GE(probe, 0);
  ::close(probe);
  rlimit tight = saved;
  tight.rlim_cur = static_cast<rlim_t>(probe) + 1;
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &tight), 0);
  Fd client;
  std::uint64_t errors = 0;
  int events_while_paused = -1;
  try {
    client = connect_client(path);  // takes the last descriptor
    ep.pump(server, 100);           // accept() fails with EMFILE
    errors = server.stats().accept_errors;
    events_while_paused = ep.pump(server, 20);
  } catch (...) {
    ::setrlimit(RLIMIT_NOFILE, &saved);
    throw;
  }
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &saved), 0);
  EXPECT_EQ(errors, 1U);
  EXPECT_EQ(events_while_paused, 0) << "the pending connection must not wake the loop while out of fds";
  EXPECT_EQ(server.stats().clients, 0U);

  // The next publish listens again and the queued connection is served.
  server.publish("{\"seq\":0}\n");
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  EXPECT_EQ(server.stats().clients, 1U);
  server.publish("{\"seq\":1}\n");
  std::string acc;
  for (int i = 0; i < 100 && acc.empty(); ++i) {
    ASSERT_TRUE(drain(client.get(), acc));
    if (acc.empty()) ::usleep(1000);
  }
  EXPECT_EQ(acc, "{\"seq\":1}\n");
}

TEST(TelemetryServer, SocketHasItsModeAndIsUnlinkedOnDestruction) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  {
    TelemetryServer server(ep.get(), path, 0664, 8, 64 * 1024);
    struct stat st{};
    ASSERT_EQ(::lstat(path.c_str(), &st), 0);
    EXPECT_TRUE(S_ISSOCK(st.st_mode));
    EXPECT_EQ(st.st_mode & 0777, 0664U);
    EXPECT_EQ(server.path(), path);
    EXPECT_TRUE(server.owns(server.listen_fd()));
    EXPECT_FALSE(server.handle_event(9999, EPOLLIN));
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_THROW(TelemetryServer(ep.get(), path, 0664, 0, 1024), std::invalid_argument);
  EXPECT_THROW(TelemetryServer(ep.get(), path, 0664, 8, 0), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
