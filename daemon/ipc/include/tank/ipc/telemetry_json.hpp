// One telemetry sample as one line of JSON (NDJSON), the format tankd
// publishes on its telemetry socket and `tankctl record` stores. The line is
// described by config/telemetry.schema.json; keep the two in step.
//
// Units are SI unless the name says otherwise (x, xd, xref in m; u_nom, u_add,
// u, flow in m^3/s; V in m^2, Vdot in m^2/s; t and wall in s). A non-finite
// number (e.g. x while the sensor delivers NaN) is written as null.
#pragma once

#include <cstdint>
#include <string>

#include "tank/ipc/telemetry_sample.hpp"

namespace tank::ipc {

// The telemetry schema version: "v" in every line and in `status`, and the
// "-vN" of config/telemetry.schema.json's $id. Bumped when a field is removed
// or its type changes; a new field does not bump it (readers ignore fields
// they do not know; docs/protocols.md, "Versioning").
inline constexpr int kTelemetrySchemaVersion = 1;

// Loop timing statistics over a recent window, computed on the I/O side
// (e.g. from a latency histogram) and attached to every line.
struct TimingSummary {
  double latency_p50_us{0.0};
  double latency_p99_us{0.0};
  double latency_max_us{0.0};
  double compute_p99_us{0.0};
};

// The line for `s`, numbered `seq` (the publisher's own counter: consecutive
// per published line, so a reader can detect lost lines), ending in '\n'.
// Fields:
//   v, seq, cycle, t, wall, state, mode, x, xd, xref, u_nom, u_add, u, flow, V,
//   Vdot, sensor_age_ms, faults, rt, law,
//   driver {read, write, samples, commands, tx_dropped, rx_discarded,
//           io_errors, reattaches},
//   timing {latency_us, compute_us, overruns, latency_p50_us, latency_p99_us,
//           latency_max_us, compute_p99_us}
// `faults` lists, without duplicates, the safety state's name when that state
// is a fault (sensor_timeout, sensor_invalid, sensor_nan, high_high) followed
// by the names (config::to_string) of the plant faults set in s.plant_faults.
// Called on the I/O thread only; it allocates (never call it on the RT thread).
std::string encode_telemetry_line(const TelemetrySample& s, std::uint64_t seq, const TimingSummary& timing);

// True for the safety states that are faults (and so appear in `faults`).
bool is_fault_state(control::SafetyState s) noexcept;

}  // namespace tank::ipc
