#include "tank/ipc/telemetry_json.hpp"

#include <array>

#include <cmath>
#include <limits>
#include <cstddef>
#include <string_view>
#include <nlohmann/json.hpp>

namespace tank::ipc {

namespace {

// Insertion-ordered, so a line reads v, seq, cycle, t, ... as documented.
using Json = nlohmann::ordered_json;

// Local on purpose: the encoder must not depend on which translation unit of
// the drivers library provides drivers::to_string(DriverStatus).
const char* driver_status_name(drivers::DriverStatus s) noexcept {
  switch (s) {
    case drivers::DriverStatus::ok: return "ok";
    case drivers::DriverStatus::no_new_sample: return "no_new_sample";
    case drivers::DriverStatus::unavailable: return "unavailable";
    case drivers::DriverStatus::io_error: return "io_error";
  }
  return "unknown";
}

// The line's object is built once per thread with every field in place; each
// encode only overwrites the values through pointers into it (the nodes of a
// fully built ordered_json never move), so the per-line cost is the dump and
// not ~40 key allocations and insertions.
// The driver's end-to-end check counters, in BusCounters' order.
constexpr std::array<const char*, 7> kE2eNames{"crc",         "dlc",      "repetition", "sequence",
                                               "lost_frames", "timeouts", "insertion"};

// can::BusState's values, as BusCounters::bus_state carries them.
const char* bus_state_name(std::uint8_t s) noexcept {
  switch (s) {
    case 1: return "error_active";
    case 2: return "error_warning";
    case 3: return "error_passive";
    case 4: return "bus_off";
    default: return "unknown";
  }
}

struct LineTemplate {
  Json root = Json::object();
  Json* seq{};
  Json* cycle{};
  Json* t{};
  Json* wall{};
  Json* state{};
  Json* mode{};
  Json* x{};
  Json* xd{};
  Json* xref{};
  Json* u_nom{};
  Json* u_add{};
  Json* u{};
  Json* flow{};
  Json* v{};
  Json* vdot{};
  Json* u_active{};
  Json* prediction{};
  Json* delta_hat{};
  Json* fault_detected{};
  Json* fault_since{};
  Json* fault_lost_flow{};
  Json* fault_alpha{};
  Json* sensor_age_ms{};
  Json* faults{};
  Json* rt{};
  Json* law{};
  Json* d_read{};
  Json* d_write{};
  Json* d_samples{};
  Json* d_commands{};
  Json* d_tx_dropped{};
  Json* d_rx_discarded{};
  Json* d_io_errors{};
  Json* d_reattaches{};
  Json* d_error_frames{};
  Json* d_bus_state{};
  Json* d_rx_bound_hits{};
  Json* d_rx_overflows{};
  Json* d_babbling{};
  Json* d_babble_events{};
  Json* d_sensor_frames_hz{};
  std::array<Json*, 7> d_e2e{};
  Json* latency_us{};
  Json* compute_us{};
  Json* overruns{};
  Json* latency_p50_us{};
  Json* latency_p99_us{};
  Json* latency_max_us{};
  Json* compute_p99_us{};

  LineTemplate() {
    root["v"] = kTelemetrySchemaVersion;  // constant: set once, never overwritten
    for (const char* k : {"seq", "cycle", "t", "wall", "state", "mode", "x", "xd", "xref", "u_nom", "u_add", "u",
                          "flow", "V", "Vdot", "u_active", "P", "delta_hat", "sensor_age_ms"}) {
      root[k] = nullptr;
    }
    root["faults"] = Json::array();
    root["fault"] = {{"detected", false}, {"since_s", nullptr}, {"lost_flow_m3_s", nullptr}, {"alpha_apparent", nullptr}};
    root["rt"] = false;
    root["law"] = nullptr;
    Json driver = Json::object();
    for (const char* k : {"read", "write", "samples", "commands", "tx_dropped", "rx_discarded", "io_errors",
                          "reattaches", "error_frames", "bus_state", "rx_bound_hits", "rx_overflows", "babbling",
                          "babble_events", "sensor_frames_hz"}) {
      driver[k] = nullptr;
    }
    Json e2e = Json::object();
    for (const char* k : kE2eNames) e2e[k] = 0;
    driver["e2e"] = std::move(e2e);
    root["driver"] = std::move(driver);
    Json timing = Json::object();
    for (const char* k : {"latency_us", "compute_us", "overruns", "latency_p50_us", "latency_p99_us",
                          "latency_max_us", "compute_p99_us"}) {
      timing[k] = nullptr;
    }
    root["timing"] = std::move(timing);

    // Only now, with nothing more to insert, take the addresses.
    seq = &root["seq"];
    cycle = &root["cycle"];
    t = &root["t"];
    wall = &root["wall"];
    state = &root["state"];
    mode = &root["mode"];
    x = &root["x"];
    xd = &root["xd"];
    xref = &root["xref"];
    u_nom = &root["u_nom"];
    u_add = &root["u_add"];
    u = &root["u"];
    flow = &root["flow"];
    v = &root["V"];
    vdot = &root["Vdot"];
    u_active = &root["u_active"];
    prediction = &root["P"];
    delta_hat = &root["delta_hat"];
    Json& fault = root["fault"];
    fault_detected = &fault["detected"];
    fault_since = &fault["since_s"];
    fault_lost_flow = &fault["lost_flow_m3_s"];
    fault_alpha = &fault["alpha_apparent"];
    sensor_age_ms = &root["sensor_age_ms"];
    faults = &root["faults"];
    rt = &root["rt"];
    law = &root["law"];
    Json& d = root["driver"];
    d_read = &d["read"];
    d_write = &d["write"];
    d_samples = &d["samples"];
    d_commands = &d["commands"];
    d_tx_dropped = &d["tx_dropped"];
    d_rx_discarded = &d["rx_discarded"];
    d_io_errors = &d["io_errors"];
    d_reattaches = &d["reattaches"];
    d_error_frames = &d["error_frames"];
    d_bus_state = &d["bus_state"];
    d_rx_bound_hits = &d["rx_bound_hits"];
    d_rx_overflows = &d["rx_overflows"];
    d_babbling = &d["babbling"];
    d_babble_events = &d["babble_events"];
    d_sensor_frames_hz = &d["sensor_frames_hz"];
    for (std::size_t i = 0; i < kE2eNames.size(); ++i) d_e2e[i] = &d["e2e"][kE2eNames[i]];
    Json& tm = root["timing"];
    latency_us = &tm["latency_us"];
    compute_us = &tm["compute_us"];
    overruns = &tm["overruns"];
    latency_p50_us = &tm["latency_p50_us"];
    latency_p99_us = &tm["latency_p99_us"];
    latency_max_us = &tm["latency_max_us"];
    compute_p99_us = &tm["compute_p99_us"];
  }
};

void set_number(Json* slot, double value) {
  if (std::isfinite(value)) {
    *slot = value;
  } else {
    *slot = nullptr;
  }
}

// Keeps the string (and its allocation) when it is unchanged, the usual case.
void set_name(Json* slot, const char* name) {
  if (slot->is_string() && slot->get_ref<const std::string&>() == name) return;
  *slot = name;
}

double seconds(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-9; }
double micros(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-3; }

}  // namespace

bool is_fault_state(control::SafetyState s) noexcept {
  switch (s) {
    case control::SafetyState::sensor_timeout:
    case control::SafetyState::sensor_invalid:
    case control::SafetyState::sensor_nan:
    case control::SafetyState::high_high:
    case control::SafetyState::driver_fault:
    case control::SafetyState::babbling: return true;
    case control::SafetyState::startup:
    case control::SafetyState::running:
    case control::SafetyState::stopped: return false;
  }
  return false;
}

std::string encode_telemetry_line(const TelemetrySample& s, std::uint64_t seq, const TimingSummary& timing) {
  thread_local LineTemplate l;

  *l.seq = seq;
  *l.cycle = s.cycle;
  set_number(l.t, seconds(s.t_ns));
  set_number(l.wall, seconds(s.wall_ns));
  set_name(l.state, control::to_string(s.state));
  set_name(l.mode, control::to_string(s.mode));
  set_number(l.x, s.x_m);
  set_number(l.xd, s.xd_m);
  set_number(l.xref, s.xref_m);
  set_number(l.u_nom, s.u_nom);
  set_number(l.u_add, s.u_add);
  set_number(l.u, s.u);
  set_number(l.flow, s.flow_m3_s);
  set_number(l.v, s.v);
  set_number(l.vdot, s.vdot);
  set_number(l.u_active, s.u_active);
  set_number(l.prediction, s.prediction_m);
  set_number(l.delta_hat, s.fault_rate_m_s);
  // The estimate of a detected fault only; null while none is detected.
  *l.fault_detected = s.fault_detected;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  set_number(l.fault_since, s.fault_detected ? seconds(s.fault_since_ns) : nan);
  set_number(l.fault_lost_flow, s.fault_detected ? s.fault_flow_m3_s : nan);
  set_number(l.fault_alpha, s.fault_detected ? 1.0 - s.fault_loe : nan);
  set_number(l.sensor_age_ms, s.sensor_age_ms);

  // The array keeps its capacity across lines; usually it is empty anyway.
  l.faults->clear();
  const char* state_fault = is_fault_state(s.state) ? control::to_string(s.state) : nullptr;
  if (state_fault != nullptr) l.faults->push_back(state_fault);
  for (std::size_t i = 0; i < config::kFaultTypeCount; ++i) {
    if ((static_cast<unsigned>(s.plant_faults) >> i & 1U) == 0U) continue;
    const char* name = config::to_string(static_cast<config::FaultType>(i));
    // The safety state sensor_invalid/sensor_nan and the plant fault of the
    // same name would otherwise appear twice.
    if (state_fault != nullptr && std::string_view(name) == state_fault) continue;
    l.faults->push_back(name);
  }

  *l.rt = s.rt;
  set_name(l.law, control::to_string(s.law_status));
  set_name(l.d_read, driver_status_name(s.read_status));
  set_name(l.d_write, driver_status_name(s.write_status));
  *l.d_samples = s.driver.samples;
  *l.d_commands = s.driver.commands;
  *l.d_tx_dropped = s.driver.tx_dropped;
  *l.d_rx_discarded = s.driver.rx_discarded;
  *l.d_io_errors = s.driver.io_errors;
  *l.d_reattaches = s.driver.reattaches;
  *l.d_error_frames = s.bus.error_frames;
  set_name(l.d_bus_state, bus_state_name(s.bus.bus_state));
  *l.d_rx_bound_hits = s.bus.rx_bound_hits;
  *l.d_rx_overflows = s.bus.rx_overflows;
  *l.d_babbling = s.bus.babbling;
  *l.d_babble_events = s.bus.babble_events;
  set_number(l.d_sensor_frames_hz, s.bus.sensor_frames_hz);
  const std::array<std::uint64_t, 7> e2e{s.bus.e2e_crc,       s.bus.e2e_dlc,         s.bus.e2e_repetition,
                                         s.bus.e2e_sequence,  s.bus.e2e_lost_frames, s.bus.e2e_timeouts,
                                         s.bus.e2e_insertion};
  for (std::size_t i = 0; i < e2e.size(); ++i) *l.d_e2e[i] = e2e[i];
  set_number(l.latency_us, micros(s.latency_ns));
  set_number(l.compute_us, micros(s.compute_ns));
  *l.overruns = s.overruns;
  set_number(l.latency_p50_us, timing.latency_p50_us);
  set_number(l.latency_p99_us, timing.latency_p99_us);
  set_number(l.latency_max_us, timing.latency_max_us);
  set_number(l.compute_p99_us, timing.compute_p99_us);

  std::string line = l.root.dump();
  line.push_back('\n');
  return line;
}

}  // namespace tank::ipc
