// The names and plain data of fault diagnosis (diagnosis.hpp): the fault
// classes the isolation answers with, the sensor verdicts the safety layer
// acts on, whether the rig's pump reports its delivered flow, and the
// reactions per class. One table per enumeration (name_table.hpp): telemetry,
// status, the journal, /metrics, the docs and the config reader take their
// names from these rows.
#pragma once

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <limits>
#include <optional>
#include <string_view>

#include "tank/control/name_table.hpp"

namespace tank::control {

// What the structured residuals isolate (docs/control.md, "Diagnosis").
enum class FaultClass : std::uint8_t {
  none,
  pump,          // the pump delivers other than commanded (PumpStatus against the command)
  leak,          // the level falls although the delivered flow says it should not (mass balance)
  sensor,        // the level reading is inconsistent with physics (jump, flatline, impossible rise)
  pump_or_leak,  // a flow discrepancy without PumpStatus: pump and leak cannot be told apart
  unknown,       // the lumped fault estimate is off but no structured residual explains it
};

struct FaultClassInfo {
  FaultClass value;
  std::string_view name;
  std::string_view meaning;
};

inline constexpr FaultClassInfo kFaultClasses[] = {
    {FaultClass::none, "none", "no fault isolated"},
    {FaultClass::pump, "pump", "the pump's reported flow differs from the command (magnitude: alpha)"},
    {FaultClass::leak, "leak",
     "the level falls faster than the delivered flow and the outlet explain (magnitude: leak flow in m^3/s)"},
    {FaultClass::sensor, "sensor",
     "the level reading jumps, flatlines or rises faster than the delivered flow can fill the tank (magnitude: "
     "offset in m)"},
    {FaultClass::pump_or_leak, "pump_or_leak",
     "the flow that reaches the tank is not what the pump was told, and no delivered-flow measurement tells pump "
     "from leak (magnitude: the lost flow in m^3/s, negative for an extra inflow)"},
    {FaultClass::unknown, "unknown", "the lumped fault estimate is off but no structured residual explains it"},
};
static_assert(valid_name_table(kFaultClasses), "one row per FaultClass, in its order, with unique names");
inline constexpr std::size_t kFaultClassCount = std::size(kFaultClasses);
inline constexpr auto kFaultClassNames = names_of(kFaultClasses);
constexpr const char* to_string(FaultClass c) noexcept { return name_of(kFaultClasses, c); }
constexpr std::optional<FaultClass> fault_class_from(std::string_view name) noexcept {
  return value_named(kFaultClasses, name);
}

// Whether the rig's pump reports its delivered flow (CAN PumpStatus).
enum class PumpStatusMode : std::uint8_t {
  absent,    // never expected; pump and leak are reported together as pump_or_leak
  optional,  // used while it arrives; without it the diagnosis degrades to pump_or_leak
  required,  // a missing or stale PumpStatus is a fault (safety state pump_status_missing)
};

struct PumpStatusModeInfo {
  PumpStatusMode value;
  std::string_view name;
  std::string_view meaning;
};

inline constexpr PumpStatusModeInfo kPumpStatusModes[] = {
    {PumpStatusMode::absent, "absent", "the pump reports no flow; pump and leak faults are reported as pump_or_leak"},
    {PumpStatusMode::optional, "optional", "PumpStatus is used while it arrives; without it, as absent"},
    {PumpStatusMode::required, "required",
     "PumpStatus must arrive: missing or stale for safety.sensor_timeout_ms is the state pump_status_missing"},
};
static_assert(valid_name_table(kPumpStatusModes), "one row per PumpStatusMode, in its order, with unique names");
inline constexpr auto kPumpStatusModeNames = names_of(kPumpStatusModes);
constexpr const char* to_string(PumpStatusMode m) noexcept { return name_of(kPumpStatusModes, m); }
constexpr std::optional<PumpStatusMode> pump_status_mode_from(std::string_view name) noexcept {
  return value_named(kPumpStatusModes, name);
}

// What tankd does when a pump fault or a leak is isolated. A sensor fault has
// no such choice: it is never compensated with the pump (flow 0, latched).
enum class FaultReaction : std::uint8_t {
  accommodate,  // the active law compensates it (alarmed), within the accommodation limits
  stop,         // flow 0 (a safety state)
};

struct FaultReactionInfo {
  FaultReaction value;
  std::string_view name;
  std::string_view meaning;
};

inline constexpr FaultReactionInfo kFaultReactions[] = {
    {FaultReaction::accommodate, "accommodate",
     "the active law compensates the fault, alarmed, until an accommodation limit is reached"},
    {FaultReaction::stop, "stop", "flow 0: the safety state fault_stop until acknowledged"},
};
static_assert(valid_name_table(kFaultReactions), "one row per FaultReaction, in its order, with unique names");
inline constexpr auto kFaultReactionNames = names_of(kFaultReactions);
constexpr const char* to_string(FaultReaction r) noexcept { return name_of(kFaultReactions, r); }
constexpr std::optional<FaultReaction> fault_reaction_from(std::string_view name) noexcept {
  return value_named(kFaultReactions, name);
}

// Which of the level-consistency checks condemned the sensor.
enum class SensorVerdict : std::uint8_t {
  ok,
  jump,         // the reading moved faster than the plant physically can
  flatline,     // the reading stopped moving although the sensor is known to be noisy
  implausible,  // the reading rose faster than the measured inflow allows (mass balance)
};

struct SensorVerdictInfo {
  SensorVerdict value;
  std::string_view name;
  std::string_view meaning;
};

inline constexpr SensorVerdictInfo kSensorVerdicts[] = {
    {SensorVerdict::ok, "ok", "the level reading is consistent with physics"},
    {SensorVerdict::jump, "jump", "the reading moved faster than the plant physically can (q_max, g, f, S)"},
    {SensorVerdict::flatline, "flatline",
     "the reading stopped moving although the sensor is declared noisy (diagnosis.sensor_noise_m)"},
    {SensorVerdict::implausible, "implausible",
     "the reading rose faster than the delivered flow can fill the tank (mass balance)"},
};
static_assert(valid_name_table(kSensorVerdicts), "one row per SensorVerdict, in its order, with unique names");
inline constexpr auto kSensorVerdictNames = names_of(kSensorVerdicts);
constexpr const char* to_string(SensorVerdict v) noexcept { return name_of(kSensorVerdicts, v); }

// What the diagnosis concludes in one cycle (telemetry, status, the safety layer).
struct DiagnosisOutput {
  FaultClass fault_class{FaultClass::none};  // latest isolated class (sticky until acknowledged or cleared)
  // On the clock of DiagnosisInput::t_s (tankd: CLOCK_MONOTONIC; tank-sim: simulated time).
  double onset_s{std::numeric_limits<double>::quiet_NaN()};     // the isolated fault's onset
  double isolated_s{std::numeric_limits<double>::quiet_NaN()};  // when it was isolated
  double alpha{std::numeric_limits<double>::quiet_NaN()};               // pump: delivered / commanded
  double leak_flow_m3_s{std::numeric_limits<double>::quiet_NaN()};      // leak / pump_or_leak: the lost flow
  double sensor_offset_m{std::numeric_limits<double>::quiet_NaN()};     // sensor: reading minus the model's level
  SensorVerdict sensor{SensorVerdict::ok};  // latched until acknowledged
  // The residuals, every cycle (0 while not computable).
  double residual_pump_m3_s{0.0};  // reported minus commanded flow, filtered
  double residual_mass_m_s{0.0};   // level rate minus f + g q_delivered(t - tau_hat), against its baseline
  double residual_jump_m{0.0};     // the level's step between two windows beyond what the model explains
  // The level the tank would have were the isolated discrepancy a sensor error
  // (the nominal model integrating the delivered flow since the onset); NaN
  // while nothing is isolated.
  double twin_level_m{std::numeric_limits<double>::quiet_NaN()};
  bool accommodation_limit{false};   // the twin reached safety.level_high_high_m - diagnosis.twin_margin_m
  bool accommodation_impossible{false};  // the law sits at q_max and the level still falls away from the setpoint
  bool stop_requested{false};        // the class's reaction is stop (diagnosis.on_pump_fault / on_leak)
};

// What the rig declares about itself, and the reactions (config diagnosis.*).
struct DiagnosisConfig {
  double sensor_noise_m{0.0};        // declared level-sensor noise (sigma); 0: unknown, the flatline check is off
  double sensor_resolution_m{1.0e-6};  // the level's quantum (the CAN frame's micrometre)
  double flow_noise_m3_s{0.0};       // declared noise of the pump's reported flow (sigma)
  PumpStatusMode pump_status{PumpStatusMode::optional};
  FaultReaction on_pump_fault{FaultReaction::accommodate};
  FaultReaction on_leak{FaultReaction::accommodate};
  // Accommodation of a lost flow stops (flow 0) once the flow spent on it
  // would, were the loss a sensor error instead, have filled the tank to
  // safety.level_high_high_m minus this margin.
  double twin_margin_m{0.05};
  friend bool operator==(const DiagnosisConfig&, const DiagnosisConfig&) = default;
};

}  // namespace tank::control
