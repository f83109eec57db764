// The telemetry line's encoders: one telemetry sample as one line of JSON
// (NDJSON), the format tankd publishes on its telemetry socket and `tankctl
// record` stores, and the fields `status` shares with it; both from the rows
// of the telemetry field table (telemetry_fields.hpp).
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "tank/ipc/telemetry_fields.hpp"
#include "tank/ipc/telemetry_sample.hpp"

namespace tank::ipc {

// The line for `s`, numbered `seq` (the publisher's own counter: consecutive
// per published line, so a reader can detect lost lines), ending in '\n': one
// JSON object with every row of telemetry_fields(), in the table's order.
// Called on the I/O thread only; it allocates (never call it on the RT thread).
std::string encode_telemetry_line(const TelemetrySample& s, std::uint64_t seq, const TimingSummary& timing);

// The value of the (non-object) row `f` for `r`, as the line writes it.
nlohmann::ordered_json field_value(const TelemetryField& f, const TelemetryRecord& r);

// Sets in `j` every row with in_status, read from `s`, under its path (the
// fields `status` shares with telemetry; objects are created as needed).
void put_status_fields(nlohmann::json& j, const TelemetrySample& s);

}  // namespace tank::ipc
