// tank-telemetry-reference: the telemetry reference, generated from the
// telemetry field table (daemon/ipc/src/telemetry_fields.cpp), so that the
// schema and the docs cannot drift from the encoder.
//
//   --schema        config/telemetry.schema.json (JSON Schema 2020-12) on stdout
//   --doc FILE      FILE (docs/protocols.md: the field table; docs/monitoring.md:
//                   tank-monitor's metrics from the rows' Prometheus mappings)
//                   with its generated blocks
//                   (<!-- BEGIN GENERATED name --> ... <!-- END GENERATED name -->)
//                   rewritten, on stdout; the prose around them is kept
//   --write DIR     rewrites the three files under the source tree DIR
//   --check DIR     exit 1, naming each file and how to regenerate it, when a
//                   committed file differs from what the table gives
//
// Not installed: a build and test tool.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "tank/cli/generated_files.hpp"
#include <nlohmann/json.hpp>

#include "tank/ipc/telemetry_fields.hpp"
#include "tank/ipc/telemetry_json.hpp"

namespace {

using tank::cli::read_file;

namespace ipc = tank::ipc;
using nlohmann::ordered_json;
using ipc::FieldType;
using ipc::TelemetryField;

constexpr const char* kSchemaPath = "config/telemetry.schema.json";
constexpr const char* kDocPath = "docs/protocols.md";
constexpr const char* kMonitoringDocPath = "docs/monitoring.md";
constexpr const char* kTablePath = "daemon/ipc/src/telemetry_fields.cpp";

struct GenerateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The rows directly under `parent` ("" for the top level), in table order.
std::vector<const TelemetryField*> children(std::string_view parent) {
  std::vector<const TelemetryField*> rows;
  for (const TelemetryField& f : ipc::telemetry_fields()) {
    if (f.parent() == parent) rows.push_back(&f);
  }
  return rows;
}

// A value of the constant row `f` (the same in every line).
ordered_json constant_value(const TelemetryField& f) {
  const ipc::TelemetrySample sample{};
  return ipc::field_value(f, ipc::TelemetryRecord{sample});
}

// --- Schema ----------------------------------------------------------------------

std::string description(const TelemetryField& f) {
  std::string d(f.meaning);
  if (!f.unit.empty()) d += " [" + std::string(f.unit) + "]";
  return d;
}

ordered_json names_enum(const TelemetryField& f) {
  ordered_json e = ordered_json::array();
  for (std::string_view n : f.names) e.push_back(n);
  return e;
}

ordered_json object_schema(std::string_view path);

ordered_json field_schema(const TelemetryField& f) {
  ordered_json s;
  switch (f.type()) {
    case FieldType::object: return object_schema(f.path);
    case FieldType::number: s["$ref"] = "#/$defs/real"; break;
    case FieldType::count:
      if (f.constant) {
        s["type"] = "integer";
        s["const"] = constant_value(f);
      } else {
        s["$ref"] = "#/$defs/count";
      }
      break;
    case FieldType::flag: s["type"] = "boolean"; break;
    case FieldType::name: s["enum"] = names_enum(f); break;
    case FieldType::names:
      s["type"] = "array";
      s["uniqueItems"] = true;
      s["items"] = {{"enum", names_enum(f)}};
      break;
  }
  s["description"] = description(f);
  return s;
}

// An object's schema: every field it holds is required and pinned, and
// fields it does not list are allowed (the versioning policy).
ordered_json properties_of(std::string_view parent, ordered_json& required) {
  ordered_json props = ordered_json::object();
  for (const TelemetryField* f : children(parent)) {
    required.push_back(f->key());
    props[std::string(f->key())] = field_schema(*f);
  }
  return props;
}

ordered_json object_schema(std::string_view path) {
  const TelemetryField* f = ipc::find_telemetry_field(path);
  ordered_json s;
  s["type"] = "object";
  s["description"] = description(*f);
  s["additionalProperties"] = true;
  ordered_json required = ordered_json::array();
  ordered_json props = properties_of(path, required);
  s["required"] = std::move(required);
  s["properties"] = std::move(props);
  return s;
}

std::string schema() {
  const std::string v = std::to_string(ipc::kTelemetrySchemaVersion);
  ordered_json s;
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  s["$id"] = "https://tankd.invalid/schemas/telemetry-v" + v + ".schema.json";
  s["title"] = "tankd telemetry line";
  s["description"] =
      "One line (one JSON object) of tankd's telemetry stream (NDJSON on the telemetry socket, and the files "
      "`tankctl record` writes). Units are SI unless the name says otherwise; a non-finite value is null. Version " +
      v +
      " (the line's `v`): within a version fields may be added, never removed, renamed or retyped, so every object "
      "here allows properties it does not list, while each listed one is pinned (docs/protocols.md, versioning).";
  s["$comment"] =
      std::string("Generated from the telemetry field table (") + kTablePath +
      ") by tank-telemetry-reference; do not edit. additionalProperties is true on every object on purpose: new "
      "fields may appear within a version. The project's own tests validate the encoder's lines with "
      "additionalProperties false, so a field the encoder writes is always described here.";
  s["type"] = "object";
  s["additionalProperties"] = true;
  ordered_json required = ordered_json::array();
  ordered_json props = properties_of("", required);
  s["required"] = std::move(required);
  s["$defs"] = {{"count", {{"type", "integer"}, {"minimum", 0}}}, {"real", {{"type", {"number", "null"}}}}};
  s["properties"] = std::move(props);
  return s.dump(2) + "\n";
}

// --- Markdown ----------------------------------------------------------------------

std::string md_cell(std::string_view s) {
  std::string out;
  for (char ch : s) {
    if (ch == '|') out += '\\';
    out += ch == '\n' ? ' ' : ch;
  }
  return out;
}

std::string code(std::string_view s) { return "`" + std::string(s) + "`"; }

std::string names_text(const TelemetryField& f) {
  std::string s;
  for (std::string_view n : f.names) s += (s.empty() ? "" : ", ") + code("\"" + std::string(n) + "\"");
  return s;
}

std::string type_text(const TelemetryField& f) {
  switch (f.type()) {
    case FieldType::object: return "object";
    case FieldType::number: return "number or null";
    case FieldType::count: return f.constant ? "integer, always " + code(constant_value(f).dump()) : "integer ≥ 0";
    case FieldType::flag: return "boolean";
    case FieldType::name: return "one of " + names_text(f);
    case FieldType::names: return "array of unique strings from " + names_text(f);
  }
  return "";
}

std::string md_fields() {
  std::string s = std::string("Generated from the telemetry field table (`") + kTablePath +
                  "`) by `tank-telemetry-reference`; edit the rows, then run `cmake --build build --target "
                  "telemetry-reference`.\n\n| field | type | unit | meaning |\n|---|---|---|---|\n";
  for (const TelemetryField& f : ipc::telemetry_fields()) {
    s += "| " + code(f.path) + " | " + md_cell(type_text(f)) + " | " + (f.unit.empty() ? "–" : md_cell(f.unit)) +
         " | " + md_cell(f.meaning) + " |\n";
  }
  return s;
}

// The fields `status` shares with telemetry, as one sentence.
std::string md_status_fields() {
  std::string list;
  for (const TelemetryField& f : ipc::telemetry_fields()) {
    if (!f.in_status) continue;
    list += (list.empty() ? "" : ", ") + code(f.path);
  }
  return "From the newest telemetry sample, under the same names and with the same meaning as in the line "
         "([fields](#fields)): " +
         list + ".\n";
}

// tank-monitor's metrics of tankd's values: a line per metric family (the
// rows sharing a metric name), as tank-monitor's /metrics renders them
// (daemon/monitor/src/metrics.cpp; telemetry_fields.hpp says how a row maps).
std::string md_metrics() {
  std::vector<std::vector<const TelemetryField*>> families;
  for (const TelemetryField& f : ipc::telemetry_fields()) {
    if (!f.metric.exported()) continue;
    const auto same = [&](const auto& family) { return family.front()->metric.name == f.metric.name; };
    if (auto it = std::find_if(families.begin(), families.end(), same); it != families.end()) {
      it->push_back(&f);
    } else {
      families.push_back({&f});
    }
  }
  const auto values = [](const TelemetryField& f) {
    std::string s;
    for (std::string_view n : f.names) s += (s.empty() ? "" : ", ") + code(n);
    return s;
  };
  std::string s =
      std::string("Generated from the telemetry field table (`") + kTablePath +
      "`) by `tank-telemetry-reference`; edit the rows' metrics, then run `cmake --build build "
      "--target telemetry-reference`.\n\n| metric | type | telemetry field | meaning |\n|---|---|---|---|\n";
  for (const auto& family : families) {
    const ipc::Metric& m = family.front()->metric;
    const TelemetryField& first = *family.front();
    std::string type = m.type == ipc::MetricType::counter ? "counter" : "gauge";
    if (first.type() == FieldType::name) type = "state set: " + values(first);
    if (first.type() == FieldType::names) type = "gauge per name: " + values(first);
    if (first.type() == FieldType::flag) type += ", 1 or 0";
    std::string fields;
    for (const TelemetryField* f : family) {
      fields += (fields.empty() ? "" : ", ") + code(f->path);
      if (!f->metric.label_value.empty()) fields += " (" + code(f->metric.label_value) + ")";
      if (f->metric.scale != 1.0) {
        std::ostringstream factor;
        factor << f->metric.scale;
        fields += " × " + factor.str();
      }
    }
    const std::string name =
        m.label.empty() ? std::string(m.name) : std::string(m.name) + "{" + std::string(m.label) + "}";
    s += "| " + code(name) + " | " + md_cell(type) + " | " + fields + " | " + md_cell(m.help) + " |\n";
  }
  return s;
}

// The generated blocks of the doc at `path` (relative to the source tree).
std::map<std::string, std::string> doc_blocks(std::string_view path) {
  if (path == kMonitoringDocPath) return {{"monitoring-metrics", md_metrics()}};
  return {{"telemetry-fields", md_fields()}, {"status-telemetry-fields", md_status_fields()}};
}

// `doc` (the file at `path` relative to the source tree) with every generated
// block's content replaced.
std::string rewrite_doc(const std::string& doc, std::string_view path, const std::string& name_for_errors) {
  return tank::cli::rewrite_generated_blocks(doc, doc_blocks(path), name_for_errors);
}

// --- Files --------------------------------------------------------------------------

// path relative to the source tree -> its generated text.
std::vector<std::pair<std::string, std::string>> generated(const std::string& dir) {
  std::vector<std::pair<std::string, std::string>> files{{kSchemaPath, schema()}};
  for (const char* path : {kDocPath, kMonitoringDocPath}) {
    const std::string full = dir + "/" + path;
    const auto doc = read_file(full);
    if (!doc) throw GenerateError(full + ": cannot read (the prose around the generated blocks lives there)");
    files.emplace_back(path, rewrite_doc(*doc, path, full));
  }
  return files;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "tank-telemetry-reference: config/telemetry.schema.json, docs/protocols.md's telemetry tables and "
      "docs/monitoring.md's metric table from the telemetry field table"};
  bool want_schema = false;
  std::string doc;
  std::string write_dir;
  std::string check_dir;
  std::string hint = "cmake --build BUILD --target telemetry-reference";
  auto* modes = app.add_option_group("mode")->require_option(1);
  modes->add_flag("--schema", want_schema, "print config/telemetry.schema.json");
  modes->add_option("--doc", doc, "print FILE with its generated blocks rewritten");
  modes->add_option("--write", write_dir, "rewrite the generated files under the source tree DIR");
  modes->add_option("--check", check_dir, "fail when a file under DIR differs from the generated one");
  app.add_option("--regenerate-hint", hint, "the command --check names to regenerate");
  CLI11_PARSE(app, argc, argv);

  try {
    if (want_schema) {
      std::cout << schema();
      return 0;
    }
    if (!doc.empty()) {
      const auto text = read_file(doc);
      if (!text) throw GenerateError(doc + ": cannot read");
      std::cout << rewrite_doc(*text, doc.ends_with("monitoring.md") ? kMonitoringDocPath : kDocPath, doc);
      return 0;
    }
    if (!write_dir.empty()) {
      tank::cli::write_generated("tank-telemetry-reference", write_dir, generated(write_dir));
      return 0;
    }
    return tank::cli::check_generated("tank-telemetry-reference", check_dir, generated(check_dir),
                                      std::string("the field table (") + kTablePath + ")", hint);
  } catch (const std::runtime_error& e) {  // GenerateError, and what tank::cli's file helpers throw
    std::cerr << "tank-telemetry-reference: " << e.what() << "\n";
    return 1;
  }
}
