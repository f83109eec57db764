// The telemetry field table: one row per field of tankd's telemetry line.
// Everything else about a field is derived from its row: the NDJSON encoder
// (encode_telemetry_line in telemetry_json.hpp iterates the rows),
// config/telemetry.schema.json and the field table of docs/protocols.md
// (tank-telemetry-reference), the fields `status` shares with telemetry, and
// tank-monitor's parser and /metrics. It is to telemetry what
// config/src/keys.cpp is to the configuration keys.
//
// A new field: a member of TelemetrySample, the line of the RT loop that sets
// it, one row in telemetry_fields.cpp; then regenerate the reference
// (`cmake --build build --target telemetry-reference`).
//
// Names follow the one naming rule: a quantity has one name,
// `<quantity>_<unit>`, which is the JSON key and the TelemetrySample member (a
// member kept in another unit for precision, e.g. t_ns for "t_s", keeps the
// quantity's name).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <variant>

#include "tank/ipc/telemetry_sample.hpp"

namespace tank::ipc {

// The telemetry schema version: "v" in every line and in `status`, and the
// "-vN" of config/telemetry.schema.json's $id. Bumped when a field is renamed,
// removed or its type changes; a new field does not bump it (readers ignore
// fields they do not know; docs/protocols.md, "Versioning").
inline constexpr int kTelemetrySchemaVersion = 2;

// Loop timing statistics over a recent window, computed on the I/O side
// (e.g. from a latency histogram) and attached to every line.
struct TimingSummary {
  double latency_p50_us{0.0};
  double latency_p99_us{0.0};
  double latency_max_us{0.0};
  double compute_p99_us{0.0};
};

// What one line is encoded from: the RT loop's sample, the publisher's line
// number and the I/O side's timing summary.
struct TelemetryRecord {
  const TelemetrySample& sample;
  std::uint64_t seq{0};
  TimingSummary timing{};
};

// A list of names without allocation (the `faults` field).
struct NameList {
  static constexpr std::size_t kCapacity = 32;  // a state and every plant fault type, with room
  std::array<const char*, kCapacity> items{};
  std::size_t size{0};
  void push_back(const char* name) noexcept {
    if (size < kCapacity) items[size++] = name;
  }
  const char* const* begin() const noexcept { return items.data(); }
  const char* const* end() const noexcept { return items.data() + size; }
};

// How a row reads its value from a record: a capture-less lambda, one of
//   number  double        JSON number; a non-finite value is written as null
//                         (so a field that is "null while X" returns NaN then)
//   count   uint64_t      JSON integer >= 0
//   flag    bool          JSON boolean
//   name    const char*   JSON string, one of the row's `names`
//   names   NameList      JSON array of unique strings, each one of `names`
// or none (std::monostate): the row is an object holding the rows whose path
// continues its own ("driver" holds "driver.read", ...).
using ReadNumber = double (*)(const TelemetryRecord&) noexcept;
using ReadCount = std::uint64_t (*)(const TelemetryRecord&) noexcept;
using ReadFlag = bool (*)(const TelemetryRecord&) noexcept;
using ReadName = const char* (*)(const TelemetryRecord&) noexcept;
using ReadNames = NameList (*)(const TelemetryRecord&) noexcept;
using FieldReader = std::variant<std::monostate, ReadNumber, ReadCount, ReadFlag, ReadName, ReadNames>;

// The JSON type of a row, in FieldReader's order.
enum class FieldType : std::uint8_t { object, number, count, flag, name, names };

// How a field appears on tank-monitor's /metrics. Reading a row's `metric`:
//   - `name` empty (type none): not exported as a metric of its own (a reader
//     may still use the field, as tank-monitor does with seq for lost lines
//     and timing.latency_us for its latency histogram).
//   - number, count: the sample `name{label="label_value"}` (just `name` when
//     `label` is empty) with the field's value times `scale`, which converts
//     the field's unit to the metric's base unit (ms -> s: 1e-3, µs -> s:
//     1e-6); no sample while the field is null or absent.
//   - flag: the same, with the value 1 (true) or 0 (false).
//   - name: a state set: one sample `name{label="<value>"}` per value in the
//     row's `names`, 1 for the field's current value and 0 for the others
//     (plus a sample 1 for a current value not in `names`); label_value is "".
//   - names: the same, 1 for each value the list holds.
// Rows with the same `name` are one metric family (one HELP and TYPE line,
// from the first such row; the rows must agree on type and help) whose samples
// differ in their label, e.g. tank_e2e_errors_total{class="crc"}. Names follow
// `tank_<quantity>_<base unit>`, counters end in `_total`.
enum class MetricType : std::uint8_t { none, gauge, counter };

struct Metric {
  std::string_view name{};
  MetricType type{MetricType::none};
  std::string_view help{};
  double scale{1.0};
  std::string_view label{};
  std::string_view label_value{};

  bool exported() const noexcept { return type != MetricType::none; }
};

struct TelemetryField {
  std::string_view path{};     // JSON path, "." between levels: "level_m", "fault.detected", "driver.e2e.crc"
  std::string_view unit{};     // unit of the JSON value as the docs write it ("m", "m³/s", "ms"); "" for none
  std::string_view meaning{};  // what the value is, for the schema's description and the docs
  FieldReader read{};
  std::span<const std::string_view> names{};  // name, names: every value the field can take
  Metric metric{};
  bool in_status{false};  // `status` has it too, under the same name, from tankd's newest sample
  bool constant{false};   // the same in every line (v): the schema pins the value

  FieldType type() const noexcept { return static_cast<FieldType>(read.index()); }
  // "crc" of "driver.e2e.crc"; "driver.e2e" is its parent ("" at the top).
  std::string_view key() const noexcept;
  std::string_view parent() const noexcept;
};

// Every field in the line's order; an object's row comes before its fields.
std::span<const TelemetryField> telemetry_fields() noexcept;

// The row of `path`, or nullptr.
const TelemetryField* find_telemetry_field(std::string_view path) noexcept;

// True for the safety states that are faults (and so appear in `faults`).
bool is_fault_state(control::SafetyState s) noexcept;

}  // namespace tank::ipc
