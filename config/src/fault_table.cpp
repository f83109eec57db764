#include "tank/config/fault_table.hpp"

#include <cstdlib>

namespace tank::config {

namespace {

// The plant of eq. 40 with the faults:
//   x' = f(xd) + alpha ((q(t - tau) + F)(1 + A(xd)) - S_o2 sqrt(2 g0 x)) / S
constexpr FaultParam<FaultSpec> kLossOfEffectivenessParams[] = {
    {"alpha", "", Range::open_closed(0.0, 1.0), true, "", "remaining effectiveness of the pump (1 = healthy)",
     &FaultSpec::alpha},
};
constexpr FaultParam<FaultSpec> kLeakParams[] = {
    {"area_m2", "m²", Range::positive(), true, "", "leak orifice area S_o2", &FaultSpec::area_m2},
};
constexpr FaultParam<FaultSpec> kAdditiveParams[] = {
    {"amplitude_m3_s", "m³/s", Range::closed(-1.0, 1.0), true, "", "amplitude A of the additive flow F",
     &FaultSpec::amplitude_m3_s},
    {"period_s", "s", Range::positive(), false, "constant F = A", "period of a sinusoidal F", &FaultSpec::period_s},
};
// The level sensor's value faults (SensorModel) and the pump's (PumpModel).
constexpr FaultParam<FaultSpec> kSensorBiasParams[] = {
    {"offset_m", "m", Range::closed(-2.0, 2.0), true, "", "offset added to every reading", &FaultSpec::offset_m},
};
constexpr FaultParam<FaultSpec> kSensorDriftParams[] = {
    {"rate_m_s", "m/s", Range::closed(-1.0, 1.0), true, "", "drift rate: the reading gains rate_m_s (t - start_s)",
     &FaultSpec::rate_m_s},
};
constexpr FaultParam<FaultSpec> kSensorSpikeParams[] = {
    {"amplitude_m", "m", Range::closed(-2.0, 2.0), true, "", "an outlier's offset from the reading",
     &FaultSpec::amplitude_m},
    {"period_s", "s", Range::positive(), true, "", "time between two outliers (the first at start_s)",
     &FaultSpec::period_s},
};
constexpr FaultParam<FaultSpec> kSensorNoiseParams[] = {
    {"noise_m", "m", Range::open_closed(0.0, 1.0), true, "",
     "standard deviation of the Gaussian noise added to every reading", &FaultSpec::noise_m},
};
constexpr FaultParam<FaultSpec> kPumpStuckParams[] = {
    {"flow_m3_s", "m³/s", Range::closed(0.0, 1.0), true, "", "the flow the stuck pump delivers",
     &FaultSpec::flow_m3_s},
};
constexpr FaultParam<FaultSpec> kFlowSensorBiasParams[] = {
    {"offset_m3_s", "m³/s", Range::closed(-1.0, 1.0), true, "", "offset added to the pump's reported flow",
     &FaultSpec::offset_m3_s},
};

constexpr FaultInfo kFaultTypes[] = {
    {FaultType::loss_of_effectiveness, "loss_of_effectiveness", kLossOfEffectivenessParams,
     "multiplies the inflow and the leak term by alpha (eq. 40)"},
    {FaultType::leak, "leak", kLeakParams, "adds a leak orifice S_o2 = area_m2 (outflow S_o2 sqrt(2 g0 x))"},
    {FaultType::additive, "additive", kAdditiveParams,
     "adds F to the delivered flow: F = A, or F = A sin(2 pi (t - start_s) / period_s); q + F never goes below 0"},
    {FaultType::sensor_silence,
     "sensor_silence",
     {},
     "the level sensor sends no samples (the last one ages); on CAN no LevelSensor frames"},
    {FaultType::sensor_invalid, "sensor_invalid", {}, "samples are flagged invalid"},
    {FaultType::sensor_nan,
     "sensor_nan",
     {},
     "samples are NaN, flagged valid (on CAN, where NaN cannot be sent: flagged invalid)"},
    {FaultType::sensor_stuck, "sensor_stuck", {},
     "the reading holds the value of its first sample under the fault, exactly (no noise)"},
    {FaultType::sensor_bias, "sensor_bias", kSensorBiasParams, "the reading is offset by offset_m"},
    {FaultType::sensor_drift, "sensor_drift", kSensorDriftParams,
     "the reading is offset by rate_m_s (t - start_s)"},
    {FaultType::sensor_spike, "sensor_spike", kSensorSpikeParams,
     "outliers: the first reading at or after start_s + k period_s (k = 0, 1, ...) is offset by amplitude_m"},
    {FaultType::pump_dead, "pump_dead", {},
     "the pump delivers 0 whatever it is told and reports that 0 flow, without fault bits"},
    {FaultType::pump_stuck, "pump_stuck", kPumpStuckParams,
     "the pump delivers flow_m3_s whatever it is told (also when told 0) and reports it"},
    {FaultType::flow_sensor_bias, "flow_sensor_bias", kFlowSensorBiasParams,
     "the pump's reported flow is offset by offset_m3_s (clamped >= 0); the delivered flow is unchanged"},
    {FaultType::pump_alarm, "pump_alarm", {},
     "the pump delivers 0 and reports its fault bit 0 (overtemperature) in PumpStatus"},
    {FaultType::sensor_noise, "sensor_noise", kSensorNoiseParams,
     "the reading gets Gaussian noise of standard deviation noise_m on top of sim.sensor_noise_m (its own "
     "generator, so the base noise is the same with and without it)"},
};
static_assert(std::size(kFaultTypes) == kFaultTypeCount, "one row per FaultType");

constexpr BusFaultInfo kBusFaultTypes[] = {
    {BusFaultType::drop, "drop", {}, "LevelSensor frames are not sent"},
    {BusFaultType::bad_crc, "bad_crc", {}, "the LevelSensor CRC byte is wrong (inverted)"},
    {BusFaultType::repeat_counter, "repeat_counter", {}, "the LevelSensor rolling counter does not advance"},
    {BusFaultType::skip_counter, "skip_counter", {}, "the LevelSensor counter jumps by 2"},
    {BusFaultType::wrong_dlc, "wrong_dlc", {}, "LevelSensor frames have DLC 7 instead of 8"},
    {BusFaultType::foreign_id, "foreign_id", {}, "an extra LevelSensor-like frame on another, unused ID (insertion)"},
    {BusFaultType::error_passive,
     "error_passive",
     {},
     "error frames (as canerrsim sends them) every 0.1 s: controller error-passive; \"restarted\" at the end"},
    {BusFaultType::bus_off,
     "bus_off",
     {},
     "bus-off error frames every 0.1 s and no LevelSensor frames; \"restarted\" at the end"},
};
static_assert(std::size(kBusFaultTypes) == kBusFaultTypeCount, "one row per BusFaultType");

constexpr bool rows_in_enum_order() {
  for (std::size_t i = 0; i < std::size(kFaultTypes); ++i) {
    if (static_cast<std::size_t>(kFaultTypes[i].type) != i) return false;
  }
  for (std::size_t i = 0; i < std::size(kBusFaultTypes); ++i) {
    if (static_cast<std::size_t>(kBusFaultTypes[i].type) != i) return false;
  }
  return true;
}
static_assert(rows_in_enum_order(), "fault table rows must be in enum order (indexed by type)");

constexpr FaultObjectKey kFaultObjectKeys[] = {
    {"type", "string", "", true, "", Range::any(), "", "the fault type (tables below)"},
    {"start_s", "number", "s", false, "0", Range::non_negative(), "", "the fault is active from start_s"},
    {"end_s", "number", "s", false, "never", Range::non_negative(), "> start_s",
     "until end_s (active for start_s <= t < end_s)"},
    {"name", "any value", "", false, "", Range::any(), "", "a free-form label for people reading the file"},
};

}  // namespace

std::span<const FaultInfo> fault_types() noexcept { return kFaultTypes; }
std::span<const BusFaultInfo> bus_fault_types() noexcept { return kBusFaultTypes; }

const FaultInfo& fault_info(FaultType t) noexcept {
  const auto i = static_cast<std::size_t>(t);
  return kFaultTypes[i < std::size(kFaultTypes) ? i : 0];
}

const BusFaultInfo& bus_fault_info(BusFaultType t) noexcept {
  const auto i = static_cast<std::size_t>(t);
  return kBusFaultTypes[i < std::size(kBusFaultTypes) ? i : 0];
}

const char* to_string(FaultType t) noexcept {
  const auto i = static_cast<std::size_t>(t);
  // Every name is a string literal, so data() is NUL-terminated.
  return i < std::size(kFaultTypes) ? kFaultTypes[i].name.data() : "unknown";
}

const char* to_string(BusFaultType t) noexcept {
  const auto i = static_cast<std::size_t>(t);
  return i < std::size(kBusFaultTypes) ? kBusFaultTypes[i].name.data() : "unknown";
}

std::span<const FaultObjectKey> fault_object_keys() noexcept { return kFaultObjectKeys; }

const FaultObjectKey& fault_object_key(std::string_view key) noexcept {
  for (const auto& k : kFaultObjectKeys) {
    if (k.key == key) return k;
  }
  std::abort();  // a key the table does not have: a bug in the reader
}

}  // namespace tank::config
