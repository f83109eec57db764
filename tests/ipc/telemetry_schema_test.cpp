// The generated JSON Schema of the telemetry line: real lines validate (also
// with additionalProperties forbidden: every field written is described), broken ones do not.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "telemetry_line_samples.hpp"

namespace {

using namespace tank::test::telemetry_line;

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
