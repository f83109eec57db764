// The telemetry field table's rows (telemetry_fields.hpp says how to read one).
#include "tank/ipc/telemetry_fields.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string_view>
#include <vector>

#include "tank/config/fault_table.hpp"
#include "tank/config/keys.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/drivers/driver.hpp"

namespace tank::ipc {

namespace {

// --- The names a name field takes ---------------------------------------------
// Each from its enumeration's one table (tank::control's name tables).

const char* bus_state_name(std::uint8_t s) noexcept { return drivers::can::to_string(drivers::can::BusState(s)); }

constexpr std::span<const std::string_view> safety_state_names() { return control::kSafetyStateNames; }
constexpr std::span<const std::string_view> law_status_names() { return control::kControlStatusNames; }
constexpr std::span<const std::string_view> driver_status_names() { return drivers::kDriverStatusNames; }
constexpr std::span<const std::string_view> bus_state_names() { return drivers::can::kBusStateNames; }
constexpr std::span<const std::string_view> fault_class_names() { return control::kFaultClassNames; }
constexpr std::span<const std::string_view> sensor_verdict_names() { return control::kSensorVerdictNames; }
// What `faults` can list: the safety states that are faults, then the plant's fault types.
std::span<const std::string_view> fault_names() {
  static const auto v = [] {
    std::vector<std::string_view> names;
    for (std::size_t i = 0; i < control::kSafetyStateCount; ++i) {
      const auto state = control::SafetyState(i);
      if (is_fault_state(state)) names.emplace_back(control::to_string(state));
    }
    // A plant fault named like a safety state (sensor_invalid, sensor_nan) is listed once.
    for (const auto& t : config::fault_types()) {
      if (std::find(names.begin(), names.end(), t.name) == names.end()) names.push_back(t.name);
    }
    return names;
  }();
  return v;
}

// --- Readers --------------------------------------------------------------------

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double seconds(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-9; }
double micros(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-3; }

// `faults`: without duplicates, the safety state's name when that state is a
// fault, then the names of the plant faults set in plant_faults.
NameList faults_of(const TelemetryRecord& r) noexcept {
  NameList l;
  const TelemetrySample& s = r.sample;
  const char* state_fault = is_fault_state(s.state) ? control::to_string(s.state) : nullptr;
  if (state_fault != nullptr) l.push_back(state_fault);
  for (std::size_t i = 0; i < config::kFaultTypeCount; ++i) {
    if ((static_cast<unsigned>(s.plant_faults) >> i & 1U) == 0U) continue;
    const char* name = config::to_string(static_cast<config::FaultType>(i));
    // The safety state sensor_invalid/sensor_nan and the plant fault of the
    // same name would otherwise appear twice.
    if (state_fault != nullptr && std::string_view(name) == state_fault) continue;
    l.push_back(name);
  }
  return l;
}
// `experiment.emulated`: the names of the fault types set in experiment_emulated.
NameList emulated_of(const TelemetryRecord& r) noexcept {
  NameList l;
  for (std::size_t i = 0; i < config::kFaultTypeCount; ++i) {
    if ((static_cast<unsigned>(r.sample.experiment_emulated) >> i & 1U) != 0U) {
      l.push_back(config::to_string(static_cast<config::FaultType>(i)));
    }
  }
  return l;
}
std::span<const std::string_view> fault_type_names() {
  static const auto v = [] {
    std::vector<std::string_view> names;
    for (const auto& t : config::fault_types()) names.push_back(t.name);
    return names;
  }();
  return v;
}
constexpr std::span<const std::string_view> experiment_end_names() { return experiment::kExperimentEndNames; }

// At most the one state's name, then every plant fault type.
static_assert(1 + config::kFaultTypeCount <= NameList::kCapacity);

// Whether the diagnosis's isolated class is one of `classes`.
constexpr bool class_is(const TelemetrySample& s, std::initializer_list<control::FaultClass> classes) noexcept {
  return std::find(classes.begin(), classes.end(), s.diagnosis.fault_class) != classes.end();
}
// A CLOCK_MONOTONIC instant in seconds; null for 0, the sample's "none".
double instant_or_null(std::int64_t ns) noexcept { return ns == 0 ? kNaN : seconds(ns); }

// The reader of a row, from an expression of the record `r` (its sample `s`).
#define TANK_READ(expr)                             \
  +[](const TelemetryRecord& r) noexcept {          \
    [[maybe_unused]] const TelemetrySample& s = r.sample; \
    return expr;                                    \
  }
// The same, a number, null while no fault is detected.
#define TANK_READ_DETECTED(expr) TANK_READ(s.fault_detected ? static_cast<double>(expr) : kNaN)
// The same, a number, null until the driver has delivered a PumpStatus.
#define TANK_READ_PUMP(expr) TANK_READ(s.pump_status_seen ? static_cast<double>(expr) : kNaN)
// The same, a number, null unless the isolated class is one of `classes`: a
// magnitude belongs to the class that gives it its meaning.
#define TANK_READ_CLASS(expr, ...) TANK_READ(class_is(s, {__VA_ARGS__}) ? static_cast<double>(expr) : kNaN)

// Metrics, as telemetry_json.hpp says to read them.
constexpr Metric gauge(std::string_view name, std::string_view help, double scale = 1.0) {
  return {.name = name, .type = MetricType::gauge, .help = help, .scale = scale};
}
constexpr Metric counter(std::string_view name, std::string_view help) {
  return {.name = name, .type = MetricType::counter, .help = help};
}
constexpr Metric labelled(Metric m, std::string_view label, std::string_view value = {}) {
  m.label = label;
  m.label_value = value;
  return m;
}

constexpr std::string_view kDriverErrors = "tank_driver_errors_total";
constexpr std::string_view kDriverErrorsHelp = "driver errors by class";
constexpr std::string_view kE2eErrors = "tank_e2e_errors_total";
constexpr std::string_view kE2eErrorsHelp = "level frames failing an end-to-end check, by IEC 61784-3 class (driver.e2e)";
// The table is laid out by hand, a row per field.
// clang-format off
const std::vector<TelemetryField>& field_table() {
  static const std::vector<TelemetryField> rows{
    {.path = "v", .meaning = "schema version of the line, the `-vN` of the schema's `$id`; it changes only when a field is renamed, removed or retyped (a new field does not change it: readers ignore fields they do not know)",
     .read = TANK_READ(std::uint64_t{kTelemetrySchemaVersion}), .metric = gauge("tank_telemetry_schema_version", "the telemetry line's schema version (field v)"),
     .in_status = true, .constant = true},
    {.path = "seq", .meaning = "published-line number, counting the published lines consecutively from 0 whatever the decimation: a gap means this client lost lines",
     .read = TANK_READ(r.seq)},
    {.path = "cycle", .meaning = "loop cycle number; it advances by the decimation from line to line, and jumps further when the RT loop dropped samples on a full telemetry ring (`ring_dropped` in `status`)",
     .read = TANK_READ(std::uint64_t{s.cycle}), .metric = counter("tank_loop_cycles_total", "RT loop cycles since tankd started (the newest line's cycle)")},
    {.path = "t_s", .unit = "s", .meaning = "`CLOCK_MONOTONIC` at the cycle's wake-up",
     .read = TANK_READ(seconds(s.t_ns))},
    {.path = "wall_s", .unit = "s", .meaning = "`CLOCK_REALTIME` at the cycle's wake-up, as Unix time",
     .read = TANK_READ(seconds(s.wall_ns)), .metric = gauge("tank_sample_timestamp_seconds", "CLOCK_REALTIME of the newest line's cycle (wall_s), as Unix time")},
    {.path = "state", .meaning = "the safety layer's state this cycle (`running` passes the law's flow, and so does the alarm `accommodation_impossible`; every other state commands flow 0; the latched ones hold until `tankctl acknowledge`)",
     .read = TANK_READ(control::to_string(s.state)), .names = safety_state_names(),
     .metric = labelled(gauge("tank_safety_state", "the safety layer's state (a state set: the current state is 1)"), "state")},
    {.path = "mode", .meaning = "control law: `nominal`, `ftc` (nominal law plus the additive FTC term) or `active_ftc` (the dead-time predictor with the observer's fault estimate)",
     .read = TANK_READ(control::to_string(s.mode)), .names = control::kControlModeNames,
     .metric = labelled(gauge("tank_control_mode", "the control law (a state set)"), "mode"), .in_status = true},
    {.path = "level_m", .unit = "m", .meaning = "level sample the cycle used (the held one when the driver has none new); null before the first sample and for a non-finite sample",
     .read = TANK_READ(s.level_m), .metric = gauge("tank_level_meters", "level the newest cycle used"), .in_status = true},
    {.path = "level_delayed_m", .unit = "m", .meaning = "delayed level x(t - d) from the controller's own history",
     .read = TANK_READ(s.level_delayed_m), .metric = gauge("tank_level_delayed_meters", "delayed level x(t - d) from the controller's history")},
    {.path = "setpoint_m", .unit = "m", .meaning = "setpoint x_ref",
     .read = TANK_READ(s.setpoint_m), .metric = gauge("tank_setpoint_meters", "setpoint x_ref"), .in_status = true},
    {.path = "u_nom_m3_s", .unit = "m³/s", .meaning = "nominal law term u_nom (eq. 37)",
     .read = TANK_READ(s.u_nom_m3_s), .metric = gauge("tank_u_nom_cubic_meters_per_second", "nominal law term u_nom (eq. 37)")},
    {.path = "u_add_m3_s", .unit = "m³/s", .meaning = "additive FTC term u_add (eq. 9); 0 in nominal mode, faded over `control.mode_blend_s` after a mode change",
     .read = TANK_READ(s.u_add_m3_s), .metric = gauge("tank_u_add_cubic_meters_per_second", "additive FTC term u_add (eq. 9)")},
    {.path = "u_m3_s", .unit = "m³/s", .meaning = "law output u_nom + u_add after saturation to [0, `control.pump_max_m3_s`]",
     .read = TANK_READ(s.u_m3_s), .metric = gauge("tank_u_cubic_meters_per_second", "law output u after saturation")},
    {.path = "flow_m3_s", .unit = "m³/s", .meaning = "flow commanded to the pump, after the safety layer (0 in every state but `running` and `accommodation_impossible`)",
     .read = TANK_READ(s.flow_m3_s), .metric = gauge("tank_flow_cubic_meters_per_second", "flow commanded to the pump, after the safety layer"), .in_status = true},
    {.path = "v_m2", .unit = "m²", .meaning = "Lyapunov function V = e²/2, e = x_ref - x (eq. 36)",
     .read = TANK_READ(s.v_m2), .metric = gauge("tank_v_square_meters", "Lyapunov function V = e^2/2 (eq. 36)")},
    {.path = "vdot_m2_s", .unit = "m²/s", .meaning = "the model's predicted dV/dt for the saturated u",
     .read = TANK_READ(s.vdot_m2_s), .metric = gauge("tank_vdot_square_meters_per_second", "the model's predicted dV/dt")},
    {.path = "u_active_m3_s", .unit = "m³/s", .meaning = "the active FTC law's output before the mode blend and saturation; computed in every mode",
     .read = TANK_READ(s.u_active_m3_s), .metric = gauge("tank_u_active_cubic_meters_per_second", "the active FTC law's output before the mode blend and saturation")},
    {.path = "prediction_m", .unit = "m", .meaning = "the level predicted one `control.input_delay_s` (tau_hat) ahead, P_k; computed in every mode",
     .read = TANK_READ(s.prediction_m), .metric = gauge("tank_prediction_meters", "the predictor's level P one dead time ahead"), .in_status = true},
    {.path = "delta_hat_m_s", .unit = "m/s", .meaning = "the extended-state observer's lumped fault estimate (faults and model error) as a level rate; computed in every mode",
     .read = TANK_READ(s.delta_hat_m_s), .metric = gauge("tank_delta_hat_meters_per_second", "the observer's lumped fault estimate delta_hat, as a level rate"), .in_status = true},
    {.path = "innovation_m", .unit = "m", .meaning = "the extended-state observer's innovation eps_k = y_k - xhat_k: the level sample minus the observer's estimate of it before the sample, what drives the estimate (0 without a sample); computed in every mode",
     .read = TANK_READ(s.innovation_m), .metric = gauge("tank_innovation_meters", "the observer's innovation eps_k, the level sample minus the observer's estimate")},
    {.path = "sensor_age_ms", .unit = "ms", .meaning = "age of the level sample: the cycle's time minus the sample's stamp; null before the first sample",
     .read = TANK_READ(s.sensor_age_ms), .metric = gauge("tank_sensor_age_seconds", "age of the level sample the cycle used", 1e-3)},
    {.path = "pump", .meaning = "the pump's own report (CAN PumpStatus; `driver.socketcan.pump_status`), when the driver delivers one: every field is null until the first PumpStatus arrives"},
    {.path = "pump.flow_m3_s", .unit = "m³/s", .meaning = "the flow the pump reports it delivers; null before the first PumpStatus",
     .read = TANK_READ_PUMP(s.pump_flow_m3_s), .metric = gauge("tank_pump_flow_cubic_meters_per_second", "the flow the pump reports it delivers (PumpStatus)"), .in_status = true},
    {.path = "pump.age_ms", .unit = "ms", .meaning = "age of the newest PumpStatus: the cycle's time minus its stamp; null before the first",
     .read = TANK_READ_PUMP(s.pump_age_ms), .metric = gauge("tank_pump_status_age_seconds", "age of the newest PumpStatus", 1e-3), .in_status = true},
    {.path = "pump.fault_bits", .meaning = "the pump's own fault bits from its newest PumpStatus (0: none; any bit set is the safety state `pump_fault`), an integer value; null before the first PumpStatus",
     .read = TANK_READ_PUMP(s.pump_fault_bits), .metric = gauge("tank_pump_fault_mask", "the pump's own fault bits from its newest PumpStatus (0: none)"), .in_status = true},
    {.path = "faults", .meaning = "without duplicates: first the safety state if it is a fault (the `fault` column of the state table: every state but the start, running and stop states), then the plant faults active now, from the scenario and injected, named as in scenario files (only the sim driver knows them: it reports them as ground truth)",
     .read = +[](const TelemetryRecord& r) noexcept { return faults_of(r); }, .names = fault_names(),
     .metric = labelled(gauge("tank_fault_active", "1 for each fault telemetry lists as active now (the safety state's, and the sim plant's ground truth)"), "fault")},
    {.path = "fault", .meaning = "the controller's own fault detection (the residual of `delta_hat_m_s` against its fault-free baseline) and the diagnosis's isolation of what the fault is (`class` and its magnitude, from the structured residuals), in every mode: estimates, where `faults` is the simulator's ground truth"},
    {.path = "fault.detected", .meaning = "a fault is detected now",
     .read = TANK_READ(s.fault_detected), .metric = gauge("tank_fault_detected", "1 while the fault detector reports a fault"), .in_status = true},
    {.path = "fault.since_s", .unit = "s", .meaning = "the detected fault's estimated onset, on the clock of `t_s` (CLOCK_MONOTONIC); null while none is detected",
     .read = TANK_READ_DETECTED(seconds(s.fault_since_ns)), .metric = gauge("tank_fault_since_seconds", "fault.since_s of the detected fault, as telemetry gives it"), .in_status = true},
    {.path = "fault.lost_flow_m3_s", .unit = "m³/s", .meaning = "the detected fault as the pump flow that does not arrive (positive: lost); null while none is detected",
     .read = TANK_READ_DETECTED(s.fault_lost_flow_m3_s), .metric = gauge("tank_fault_lost_flow_cubic_meters_per_second", "the detected fault as a lost pump flow"), .in_status = true},
    {.path = "fault.alpha_apparent", .meaning = "the detected fault as an apparent remaining effectiveness alpha of the pump (1: nothing lost); null while none is detected",
     .read = TANK_READ_DETECTED(s.fault_alpha_apparent), .metric = gauge("tank_fault_alpha_apparent_ratio", "the detected fault as an apparent pump effectiveness alpha"), .in_status = true},
    {.path = "fault.class", .meaning = "the fault class the diagnosis isolated (`none` while nothing is isolated); it stays until the fault clears or a latched state is acknowledged (`tankctl acknowledge`)",
     .read = TANK_READ(control::to_string(s.diagnosis.fault_class)), .names = fault_class_names(),
     .metric = labelled(gauge("tank_fault_class", "the fault class the diagnosis isolated (a state set: the current class is 1)"), "class"), .in_status = true},
    {.path = "fault.onset_s", .unit = "s", .meaning = "the isolated fault's estimated onset, on the clock of `t_s` (CLOCK_MONOTONIC); null while none is isolated",
     .read = TANK_READ(instant_or_null(s.diagnosis_onset_ns)), .in_status = true},
    {.path = "fault.isolated_s", .unit = "s", .meaning = "when the diagnosis isolated the fault, on the clock of `t_s` (CLOCK_MONOTONIC); null while none is isolated",
     .read = TANK_READ(instant_or_null(s.diagnosis_isolated_ns)), .in_status = true},
    {.path = "fault.alpha", .meaning = "class `pump`: the pump's effectiveness alpha, its reported flow over the commanded one (1: nothing lost); null for every other class",
     .read = TANK_READ_CLASS(s.diagnosis.alpha, control::FaultClass::pump), .metric = gauge("tank_fault_alpha_ratio", "class pump: the pump's delivered over its commanded flow"), .in_status = true},
    {.path = "fault.leak_flow_m3_s", .unit = "m³/s", .meaning = "class `leak` or `pump_or_leak`: the flow lost from the tank or on its way to it; null for every other class",
     .read = TANK_READ_CLASS(s.diagnosis.leak_flow_m3_s, control::FaultClass::leak, control::FaultClass::pump_or_leak), .metric = gauge("tank_fault_leak_flow_cubic_meters_per_second", "class leak or pump_or_leak: the lost flow"), .in_status = true},
    {.path = "fault.sensor_offset_m", .unit = "m", .meaning = "class `sensor`: the level reading minus the model's level; null for every other class",
     .read = TANK_READ_CLASS(s.diagnosis.sensor_offset_m, control::FaultClass::sensor), .metric = gauge("tank_fault_sensor_offset_meters", "class sensor: the level reading minus the model's level"), .in_status = true},
    {.path = "fault.sensor_check", .meaning = "the level-consistency checks' verdict on the sensor (`ok`, or the check that condemned it; held until acknowledged)",
     .read = TANK_READ(control::to_string(s.diagnosis.sensor)), .names = sensor_verdict_names(),
     .metric = labelled(gauge("tank_sensor_check", "the level-consistency checks' verdict on the sensor (a state set)"), "verdict"), .in_status = true},
    {.path = "residual", .meaning = "the diagnosis's structured residuals, every cycle (0 while one cannot be computed)"},
    {.path = "residual.pump_m3_s", .unit = "m³/s", .meaning = "the pump's reported minus its commanded flow, filtered (0 without PumpStatus)",
     .read = TANK_READ(s.diagnosis.residual_pump_m3_s), .metric = gauge("tank_residual_pump_cubic_meters_per_second", "the pump's reported minus its commanded flow, filtered"), .in_status = true},
    {.path = "residual.mass_m_s", .unit = "m/s", .meaning = "the mass balance: the level's rate minus what the model gives for the delivered flow, against its fault-free baseline",
     .read = TANK_READ(s.diagnosis.residual_mass_m_s), .metric = gauge("tank_residual_mass_meters_per_second", "the mass-balance residual, as a level rate"), .in_status = true},
    {.path = "residual.jump_m", .unit = "m", .meaning = "the level's step between two windows beyond what the model explains",
     .read = TANK_READ(s.diagnosis.residual_jump_m), .metric = gauge("tank_residual_jump_meters", "the level's step beyond what the model explains"), .in_status = true},
    {.path = "residual.twin_level_m", .unit = "m", .meaning = "the level the tank would have were the isolated discrepancy a sensor error (the nominal model integrating the delivered flow since the onset); the accommodation stops before it reaches `safety.level_high_high_m` - `diagnosis.twin_margin_m`; null while nothing is isolated",
     .read = TANK_READ(s.diagnosis.twin_level_m), .metric = gauge("tank_twin_level_meters", "the level were the isolated discrepancy a sensor error"), .in_status = true},
    {.path = "experiment", .meaning = "the experiment tankd plays (`tankctl experiment run`): its schedule drives `setpoint_m` and `mode` while it runs"},
    {.path = "experiment.active", .meaning = "an experiment runs this cycle",
     .read = TANK_READ(s.experiment_active), .metric = gauge("tank_experiment_active", "1 while tankd plays an experiment")},
    {.path = "experiment.run", .meaning = "the running experiment's number, else the last one's: experiments started since tankd started (0: none yet)",
     .read = TANK_READ(std::uint64_t{s.experiment_run}), .metric = gauge("tank_experiment_run", "the running or last experiment's number since tankd started")},
    {.path = "experiment.t_s", .unit = "s", .meaning = "seconds since the running experiment's start, on the loop's monotonic clock (its schedule's and its faults' time); null while none runs",
     .read = TANK_READ(s.experiment_active ? s.experiment_t_s : kNaN)},
    {.path = "experiment.setpoint_entry", .meaning = "the index of the experiment's `setpoint` entry in effect, an integer value; null before its first entry and while none runs",
     .read = TANK_READ(s.experiment_active && s.experiment_setpoint_entry >= 0 ? static_cast<double>(s.experiment_setpoint_entry) : kNaN)},
    {.path = "experiment.emulated", .meaning = "the experiment's faults tankd emulates this cycle (on a driver that does not simulate the plant, with `experiment.allow_fault_emulation`), named as in scenario files; the faults the sim driver plays are in `faults`",
     .read = +[](const TelemetryRecord& r) noexcept { return emulated_of(r); }, .names = fault_type_names(),
     .metric = labelled(gauge("tank_experiment_emulated_fault", "1 for each fault tankd emulates now"), "fault")},
    {.path = "experiment.sent_flow_m3_s", .unit = "m³/s", .meaning = "the flow command the driver was sent: `flow_m3_s`, scaled or offset while a pump fault is emulated (then clamped to [0, `control.pump_max_m3_s`]; exactly 0 in the safe state); the estimators are fed `flow_m3_s`, the command the controller believes it sent",
     .read = TANK_READ(s.experiment_sent_flow_m3_s)},
    {.path = "experiment.true_level_m", .unit = "m", .meaning = "the driver's level reading before an emulated sensor offset (`level_m` is the reading the law used); null before the first sample",
     .read = TANK_READ(s.experiment_true_level_m)},
    {.path = "experiment.ended", .meaning = "how the last experiment ended: `none` (none has), `completed` (it ran to its `duration_s`), `aborted_operator` (`tankctl experiment abort`, tankctl's Ctrl-C, or tankd stopping), `aborted_safety` (the safety layer entered a fault state), `fault_rejected` (the sim plant refused one of its faults at the start)",
     .read = TANK_READ(experiment::to_string(s.experiment_ended)), .names = experiment_end_names(),
     .metric = labelled(gauge("tank_experiment_ended", "how the last experiment ended (a state set)"), "how")},
    {.path = "rt", .meaning = "true when the RT thread was granted `SCHED_FIFO`; false when it was refused and the loop runs best-effort",
     .read = TANK_READ(s.rt), .metric = gauge("tank_loop_realtime", "1 when the RT thread runs under SCHED_FIFO, 0 best-effort")},
    {.path = "law", .meaning = "status of the control law this cycle: `ok`; `saturated_low` or `saturated_high` (clamped to 0 or q_max); `non_finite_input` (a NaN or infinite measurement: u = 0, not stored in the history); `non_finite_output` (e.g. g = 0: u = 0)",
     .read = TANK_READ(control::to_string(s.law_status)), .names = law_status_names(),
     .metric = labelled(gauge("tank_law_status", "the control law's status this cycle (a state set)"), "status")},
    {.path = "driver", .meaning = "the driver's status and counters"},
    {.path = "driver.read", .meaning = "result of this cycle's read: `unavailable` (CAN bus off or error-passive, interface down or gone) makes the safety layer go to `driver_fault`",
     .read = TANK_READ(drivers::to_string(s.read_status)), .names = driver_status_names(),
     .metric = labelled(gauge("tank_driver_read_status", "result of the cycle's driver read (a state set)"), "status")},
    {.path = "driver.write", .meaning = "result of this cycle's pump command",
     .read = TANK_READ(drivers::to_string(s.write_status)), .names = driver_status_names(),
     .metric = labelled(gauge("tank_driver_write_status", "result of the cycle's pump command (a state set)"), "status")},
    {.path = "driver.samples", .meaning = "new level samples the driver delivered",
     .read = TANK_READ(s.driver.samples), .metric = counter("tank_driver_samples_total", "level samples the driver delivered")},
    {.path = "driver.commands", .meaning = "pump commands written",
     .read = TANK_READ(s.driver.commands), .metric = counter("tank_driver_commands_total", "pump commands written")},
    {.path = "driver.tx_dropped", .meaning = "pump commands that could not be sent (`ENOBUFS`, `EAGAIN`)",
     .read = TANK_READ(s.driver.tx_dropped), .metric = labelled(counter(kDriverErrors, kDriverErrorsHelp), "class", "tx_dropped")},
    {.path = "driver.rx_discarded", .meaning = "older valid level frames superseded by a newer one within one read (the newest wins)",
     .read = TANK_READ(s.driver.rx_discarded), .metric = counter("tank_driver_rx_discarded_total", "older level frames superseded within one read")},
    {.path = "driver.io_errors", .meaning = "failed I/O calls, e.g. a bus-off restart refused for want of `CAP_NET_ADMIN`",
     .read = TANK_READ(s.driver.io_errors), .metric = labelled(counter(kDriverErrors, kDriverErrorsHelp), "class", "io_error")},
    {.path = "driver.reattaches", .meaning = "times the CAN interface came back and the driver attached to it again",
     .read = TANK_READ(s.driver.reattaches), .metric = counter("tank_driver_reattaches_total", "times the CAN interface came back and was attached again")},
    {.path = "driver.error_frames", .meaning = "CAN controller error frames received (CAN driver only: the sim driver reports 0)",
     .read = TANK_READ(s.bus.error_frames), .metric = labelled(counter(kDriverErrors, kDriverErrorsHelp), "class", "error_frame")},
    {.path = "driver.bus_state", .meaning = "the last CAN bus state that error frames or libsocketcan reported (CAN driver only: the sim driver reports `unknown`)",
     .read = TANK_READ(bus_state_name(s.bus.bus_state)), .names = bus_state_names(),
     .metric = labelled(gauge("tank_can_bus_state", "the CAN bus state the driver last saw (a state set)"), "state")},
    {.path = "driver.rx_bound_hits", .meaning = "reads that stopped at `driver.socketcan.max_rx_per_cycle` frames, leaving the rest queued for the next cycle (CAN driver only)",
     .read = TANK_READ(s.bus.rx_bound_hits), .metric = counter("tank_driver_rx_bound_hits_total", "cycles whose CAN drain stopped at driver.socketcan.max_rx_per_cycle")},
    {.path = "driver.rx_overflows", .meaning = "received frames the kernel dropped because the socket's receive buffer (`driver.socketcan.rcvbuf_bytes`) was full (`SO_RXQ_OVFL`; CAN driver only)",
     .read = TANK_READ(s.bus.rx_overflows), .metric = counter("tank_driver_rx_overflows_total", "frames the kernel dropped on a full receive buffer (SO_RXQ_OVFL)")},
    {.path = "driver.babbling", .meaning = "a node babbles on the level sensor's ID: frames far above `plant.sensor_rate_hz`, or reads at the bound for `driver.socketcan.babble_bound_cycles` cycles in a row; the safety layer holds flow 0 (state `babbling`) while it lasts (CAN driver only: the sim driver reports false)",
     .read = TANK_READ(s.bus.babbling), .metric = gauge("tank_bus_babbling", "1 while a node babbles on the level sensor's ID")},
    {.path = "driver.babble_events", .meaning = "babbling episodes so far (CAN driver only)",
     .read = TANK_READ(s.bus.babble_events), .metric = counter("tank_bus_babble_events_total", "babbling-node episodes since tankd started")},
    {.path = "driver.sensor_frames_hz", .unit = "Hz", .meaning = "frames on the level sensor's ID, valid or not, per second over the babbling detector's last window (10 sensor periods, at least 100 ms); about `plant.sensor_rate_hz` on a healthy bus, at most `max_rx_per_cycle` per cycle while flooded (CAN driver only: the sim driver reports 0)",
     .read = TANK_READ(s.bus.sensor_frames_hz), .metric = gauge("tank_bus_sensor_frame_rate_hertz", "frames per second on the level sensor's ID, over the detector's window")},
    {.path = "driver.e2e", .meaning = "end-to-end check counters of the received level frames, by IEC 61784-3 communication error class (CAN driver only: the sim driver reports 0); a frame that fails a check is never used"},
    {.path = "driver.e2e.crc", .meaning = "corruption: the CRC byte does not match the message's data ID and bytes 0-6 (frame rejected; a frame of another type on the ID fails here)",
     .read = TANK_READ(s.bus.e2e_crc), .metric = labelled(counter(kE2eErrors, kE2eErrorsHelp), "class", "crc")},
    {.path = "driver.e2e.dlc", .meaning = "corruption: the DLC is not 8, or a reserved bit or byte is not 0 (frame rejected)",
     .read = TANK_READ(s.bus.e2e_dlc), .metric = labelled(counter(kE2eErrors, kE2eErrorsHelp), "class", "dlc")},
    {.path = "driver.e2e.repetition", .meaning = "unintended repetition: the same rolling counter as the last accepted frame (frame rejected)",
     .read = TANK_READ(s.bus.e2e_repetition), .metric = labelled(counter(kE2eErrors, kE2eErrorsHelp), "class", "repetition")},
    {.path = "driver.e2e.sequence", .meaning = "incorrect sequence: the counter jumped (the frame is accepted: it is the newest data)",
     .read = TANK_READ(s.bus.e2e_sequence), .metric = labelled(counter(kE2eErrors, kE2eErrorsHelp), "class", "sequence")},
    {.path = "driver.e2e.lost_frames", .meaning = "loss: frames missing in those jumps",
     .read = TANK_READ(s.bus.e2e_lost_frames), .metric = counter("tank_e2e_lost_frames_total", "level frames missing in counter jumps")},
    {.path = "driver.e2e.timeouts", .meaning = "loss or unacceptable delay: silences longer than `safety.sensor_timeout_ms`, once per silence",
     .read = TANK_READ(s.bus.e2e_timeouts), .metric = labelled(counter(kE2eErrors, kE2eErrorsHelp), "class", "timeouts")},
    {.path = "driver.e2e.insertion", .meaning = "insertion, masquerade or addressing: an extended-ID, RTR or CAN FD frame on a received ID (frames on other IDs never pass the kernel filter)",
     .read = TANK_READ(s.bus.e2e_insertion), .metric = labelled(counter(kE2eErrors, kE2eErrorsHelp), "class", "insertion")},
    {.path = "timing", .meaning = "the RT loop's timing"},
    {.path = "timing.latency_us", .unit = "µs", .meaning = "this cycle's wake-up latency, wake-up minus deadline",
     .read = TANK_READ(micros(s.latency_ns))},
    {.path = "timing.compute_us", .unit = "µs", .meaning = "this cycle's work, from wake-up to the end of its computation",
     .read = TANK_READ(micros(s.compute_ns))},
    {.path = "timing.overruns", .meaning = "cycles skipped so far because their deadline had already passed",
     .read = TANK_READ(std::uint64_t{s.overruns}), .metric = counter("tank_loop_overruns_total", "cycles skipped because their deadline had passed, since tankd started")},
    {.path = "timing.latency_p50_us", .unit = "µs", .meaning = "median wake-up latency since start, from 1 µs bins: a bin is reported by its upper edge (never above the maximum), and everything from 20 ms up falls in the last bin, reported as 20001",
     .read = TANK_READ(r.timing.latency_p50_us), .metric = gauge("tank_loop_latency_p50_seconds", "median wake-up latency since tankd started", 1e-6)},
    {.path = "timing.latency_p99_us", .unit = "µs", .meaning = "99th percentile of the wake-up latency since start, binned as latency_p50_us",
     .read = TANK_READ(r.timing.latency_p99_us), .metric = gauge("tank_loop_latency_p99_seconds", "99th percentile of the wake-up latency since tankd started", 1e-6)},
    {.path = "timing.latency_max_us", .unit = "µs", .meaning = "largest wake-up latency since start, exact",
     .read = TANK_READ(r.timing.latency_max_us), .metric = gauge("tank_loop_latency_max_seconds", "largest wake-up latency since tankd started", 1e-6)},
    {.path = "timing.compute_p99_us", .unit = "µs", .meaning = "99th percentile of the cycle's work since start, binned as latency_p50_us",
     .read = TANK_READ(r.timing.compute_p99_us), .metric = gauge("tank_loop_compute_p99_seconds", "99th percentile of the cycle's work since tankd started", 1e-6)},
  };
  return rows;
}
// clang-format on

#undef TANK_READ_CLASS
#undef TANK_READ_PUMP
#undef TANK_READ_DETECTED
#undef TANK_READ

}  // namespace

std::span<const TelemetryField> telemetry_fields() noexcept { return field_table(); }

const TelemetryField* find_telemetry_field(std::string_view path) noexcept {
  for (const TelemetryField& f : field_table()) {
    if (f.path == path) return &f;
  }
  return nullptr;
}

std::string_view TelemetryField::key() const noexcept {
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? path : path.substr(dot + 1);
}

std::string_view TelemetryField::parent() const noexcept {
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? std::string_view{} : path.substr(0, dot);
}

bool is_fault_state(control::SafetyState s) noexcept { return control::is_fault(s); }

}  // namespace tank::ipc
