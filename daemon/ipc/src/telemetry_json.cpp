#include "tank/ipc/telemetry_json.hpp"

#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace tank::ipc {

namespace {

// Insertion-ordered, so a line reads its fields in the table's order.
using Json = nlohmann::ordered_json;

// The node at `path` under `root`, created (null) when missing.
template <typename J>
J& node_at(J& root, std::string_view path) {
  J* node = &root;
  while (!path.empty()) {
    const auto dot = path.find('.');
    node = &(*node)[std::string(path.substr(0, dot))];
    path = dot == std::string_view::npos ? std::string_view{} : path.substr(dot + 1);
  }
  return *node;
}

void set_number(Json& slot, double value) {
  if (std::isfinite(value)) {
    slot = value;
  } else {
    slot = nullptr;
  }
}

// Keeps the string (and its allocation) when it is unchanged, the usual case.
void set_name(Json& slot, const char* name) {
  if (slot.is_string() && slot.get_ref<const std::string&>() == name) return;
  slot = name;
}

// The array keeps its capacity across lines; usually it is empty anyway.
void set_names(Json& slot, const NameList& names) {
  slot.clear();
  for (const char* name : names) slot.push_back(name);
}

void set_value(Json& slot, const TelemetryField& f, const TelemetryRecord& r) {
  switch (f.type()) {
    case FieldType::object: break;
    case FieldType::number: set_number(slot, std::get<ReadNumber>(f.read)(r)); break;
    case FieldType::count: slot = std::get<ReadCount>(f.read)(r); break;
    case FieldType::flag: slot = std::get<ReadFlag>(f.read)(r); break;
    case FieldType::name: set_name(slot, std::get<ReadName>(f.read)(r)); break;
    case FieldType::names: set_names(slot, std::get<ReadNames>(f.read)(r)); break;
  }
}

// The line's object is built once per thread with every field in place; each
// encode only overwrites the values through pointers into it (the nodes of a
// fully built ordered_json never move), so the per-line cost is the dump and
// not ~60 key allocations and insertions. Each slot keeps its row's reader
// unwrapped, so that a line costs one indirect call per field.
struct LineTemplate {
  struct Slot {
    Json* value;
    FieldType type;
    union {
      ReadNumber number;
      ReadCount count;
      ReadFlag flag;
      ReadName name;
      ReadNames names;
    } read;
  };
  Json root = Json::object();
  std::vector<Slot> slots;

  LineTemplate() {
    const TelemetrySample defaults{};
    const TelemetryRecord record{defaults};
    for (const TelemetryField& f : telemetry_fields()) {
      Json& node = node_at(root, f.path);
      if (f.type() == FieldType::object) {
        node = Json::object();
      } else if (f.type() == FieldType::names) {
        node = Json::array();
      } else if (f.constant) {
        set_value(node, f, record);  // set once, never overwritten
      }
    }
    // Only now, with nothing more to insert, take the addresses.
    for (const TelemetryField& f : telemetry_fields()) {
      if (f.type() == FieldType::object || f.constant) continue;
      Slot slot{&node_at(root, f.path), f.type(), {}};
      switch (f.type()) {
        case FieldType::object: break;
        case FieldType::number: slot.read.number = std::get<ReadNumber>(f.read); break;
        case FieldType::count: slot.read.count = std::get<ReadCount>(f.read); break;
        case FieldType::flag: slot.read.flag = std::get<ReadFlag>(f.read); break;
        case FieldType::name: slot.read.name = std::get<ReadName>(f.read); break;
        case FieldType::names: slot.read.names = std::get<ReadNames>(f.read); break;
      }
      slots.push_back(slot);
    }
  }

  void fill(const TelemetryRecord& r) const {
    for (const Slot& slot : slots) {
      Json& v = *slot.value;
      switch (slot.type) {
        case FieldType::object: break;
        case FieldType::number: set_number(v, slot.read.number(r)); break;
        case FieldType::count: v = slot.read.count(r); break;
        case FieldType::flag: v = slot.read.flag(r); break;
        case FieldType::name: set_name(v, slot.read.name(r)); break;
        case FieldType::names: set_names(v, slot.read.names(r)); break;
      }
    }
  }
};

}  // namespace

nlohmann::ordered_json field_value(const TelemetryField& f, const TelemetryRecord& r) {
  Json j = f.type() == FieldType::names ? Json::array() : Json();
  set_value(j, f, r);
  return j;
}

void put_status_fields(nlohmann::json& j, const TelemetrySample& s) {
  const TelemetryRecord record{s};
  for (const TelemetryField& f : telemetry_fields()) {
    if (f.in_status && f.type() != FieldType::object) node_at(j, f.path) = field_value(f, record);
  }
}

std::string encode_telemetry_line(const TelemetrySample& s, std::uint64_t seq, const TimingSummary& timing) {
  thread_local LineTemplate l;
  const TelemetryRecord record{s, seq, timing};
  l.fill(record);
  std::string line = l.root.dump();
  line.push_back('\n');
  return line;
}

}  // namespace tank::ipc
