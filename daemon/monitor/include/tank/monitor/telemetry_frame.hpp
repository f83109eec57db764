// One telemetry line as tank-monitor reads it: the value of each row of
// tankd's telemetry field table (ipc::telemetry_fields()) that the line has.
//
// The parser walks the table's rows, so a field added to the table is read
// (and exported on /metrics from the row's Prometheus mapping) with no code
// here. Every field is optional: a line without one (an older tankd, a null)
// leaves it absent, and fields the table does not list are ignored. Names
// (the state, the mode, the statuses, the faults) are kept only when they look
// like names ([a-z0-9_], 1..32 characters): they become label values. Parsing
// happens on the monitor's telemetry thread, never in tankd.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "tank/ipc/telemetry_fields.hpp"

namespace tank::monitor {

// At most this many names are kept of a `names` field.
inline constexpr std::size_t kMaxNames = 32;

// A field's value as read from a line, in the alternative of its row's type:
// number (double), count (uint64), flag (bool), name (string), names (the
// list); std::monostate when the line does not have it (absent, null, of
// another type, or a name that cannot be a label value).
using FieldValue = std::variant<std::monostate, double, std::uint64_t, bool, std::string, std::vector<std::string>>;

class Frame {
 public:
  Frame();  // every field absent

  // The value of `row`, a row of ipc::telemetry_fields().
  const FieldValue& operator[](const ipc::TelemetryField& row) const { return values_[index(row)]; }
  FieldValue& operator[](const ipc::TelemetryField& row) { return values_[index(row)]; }
  // The value as T when the line has it, else nullptr.
  template <typename T>
  const T* get(const ipc::TelemetryField& row) const {
    return std::get_if<T>(&(*this)[row]);
  }
  bool has(const ipc::TelemetryField& row) const { return !std::holds_alternative<std::monostate>((*this)[row]); }

 private:
  static std::size_t index(const ipc::TelemetryField& row);
  std::vector<FieldValue> values_;  // by the row's position in telemetry_fields()
};

// The row of `path`. Throws std::logic_error when the table has none: a path
// named in the monitor's code that the table no longer has (the unit tests
// reach every such use).
const ipc::TelemetryField& field(std::string_view path);

// A line is a Frame, a refusal from tankd ({"error": "..."}, e.g. too many
// telemetry clients), or invalid (not a JSON object); `error` says why.
struct ParsedLine {
  enum class Kind : std::uint8_t { frame, refused, invalid };
  Kind kind{Kind::invalid};
  Frame frame;
  std::string error;
};
ParsedLine parse_line(std::string_view line);

// True for [a-z0-9_]{1,32}.
bool is_label_name(std::string_view s) noexcept;

}  // namespace tank::monitor
