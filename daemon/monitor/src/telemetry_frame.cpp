#include "tank/monitor/telemetry_frame.hpp"

#include <stdexcept>

#include <nlohmann/json.hpp>

namespace tank::monitor {

namespace {

using ipc::FieldType;
using ipc::TelemetryField;
using nlohmann::json;

// The node at the dotted `path` under `root`, or nullptr when a level is
// missing or not an object.
const json* node_at(const json& root, std::string_view path) {
  const json* node = &root;
  for (;;) {
    if (!node->is_object()) return nullptr;
    const auto dot = path.find('.');
    const auto it = node->find(path.substr(0, dot));
    if (it == node->end()) return nullptr;
    node = &*it;
    if (dot == std::string_view::npos) return node;
    path.remove_prefix(dot + 1);
  }
}

// The row's value from its JSON node, as FieldValue documents it. Non-finite
// numbers cannot come from JSON (tankd writes them as null: absent).
FieldValue value_of(const TelemetryField& row, const json& v) {
  switch (row.type()) {
    case FieldType::object: break;
    case FieldType::number:
      if (v.is_number()) return v.get<double>();
      break;
    case FieldType::count:
      if (v.is_number_unsigned()) return v.get<std::uint64_t>();
      if (v.is_number_integer() && v.get<std::int64_t>() >= 0) return static_cast<std::uint64_t>(v.get<std::int64_t>());
      break;
    case FieldType::flag:
      if (v.is_boolean()) return v.get<bool>();
      break;
    case FieldType::name:
      if (v.is_string() && is_label_name(v.get_ref<const std::string&>())) return v.get<std::string>();
      break;
    case FieldType::names: {
      if (!v.is_array()) break;
      std::vector<std::string> names;
      for (const json& item : v) {
        if (names.size() >= kMaxNames) break;
        if (item.is_string() && is_label_name(item.get_ref<const std::string&>())) {
          names.push_back(item.get<std::string>());
        }
      }
      return names;
    }
  }
  return std::monostate{};
}

}  // namespace

Frame::Frame() : values_(ipc::telemetry_fields().size()) {}

std::size_t Frame::index(const TelemetryField& row) {
  const auto rows = ipc::telemetry_fields();
  const auto i = static_cast<std::size_t>(&row - rows.data());
  if (i >= rows.size()) throw std::logic_error("tank::monitor::Frame: not a row of ipc::telemetry_fields()");
  return i;
}

const TelemetryField& field(std::string_view path) {
  const TelemetryField* row = ipc::find_telemetry_field(path);
  if (row == nullptr) throw std::logic_error("the telemetry field table has no field " + std::string(path));
  return *row;
}

bool is_label_name(std::string_view s) noexcept {
  if (s.empty() || s.size() > 32) return false;
  for (char c : s) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return true;
}

ParsedLine parse_line(std::string_view line) {
  ParsedLine out;
  json j = json::parse(line.begin(), line.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    out.error = "not JSON";
    return out;
  }
  if (!j.is_object()) {
    out.error = "not a JSON object";
    return out;
  }
  // A refusal is an object with "error" and none of a line's fields.
  static const TelemetryField& seq = field("seq");
  if (const auto e = j.find("error"); e != j.end() && !j.contains(seq.path)) {
    out.kind = ParsedLine::Kind::refused;
    out.error = e->is_string() ? e->get<std::string>() : e->dump();
    return out;
  }
  for (const TelemetryField& row : ipc::telemetry_fields()) {
    if (row.type() == FieldType::object) continue;
    if (const json* v = node_at(j, row.path)) out.frame[row] = value_of(row, *v);
  }
  out.kind = ParsedLine::Kind::frame;
  return out;
}

}  // namespace tank::monitor
