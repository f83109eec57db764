// driver.type "sim": the simulated rig (hil::Plant and hil::SensorModel)
// behind the Driver interface, running in real time.
//
// Time. activate(now) makes `now` plant time 0 (or, after a deactivate, the
// plant time where it stopped). Every read(now) advances the plant with fixed
// steps of sim.step_s until plant time catches up with the wall time elapsed
// since activation, using the pump flow of the last write() (a zero-order
// hold over the cycle). One read advances at most kMaxCatchUpS of plant
// time: after a longer stall the excess is dropped, plant time stays behind
// wall time by it from then on, and plant_lag_events() counts the event.
//
// Faults. The scenario's faults (the file SimDriverParams::scenario_path, or
// the Scenario given in SimDriverParams::scenario) are evaluated at plant time. inject_fault() adds a fault
// whose window counts from the injection: start_s/end_s are shifted by the
// current plant time into a second fixed-capacity schedule, which
// clear_faults() empties (the scenario's faults stay). Sensor faults act on
// the samples read() returns (SensorModel), the pump faults on the pump
// (pump_output_m3_s before the pipe, PumpModel's report), the others on the
// plant.
//
// Pump status. With plant.pump_reports_flow the pump's report is measured at
// every read(): read_pump_status() returns it (ok once per read, then
// no_new_sample), and pump_status_mode() is required; without, absent and
// read_pump_status() never has one.
//
// Real time. configure() allocates everything (plant histories, schedules,
// noise generator). read/write/deactivate/inject_fault/clear_faults/
// active_faults/counters and the observers below never throw, allocate,
// lock or do I/O.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string_view>

#include "tank/config/config.hpp"
#include "tank/drivers/driver.hpp"
#include "tank/drivers/fault_injector.hpp"
#include "tank/hil/plant.hpp"
#include "tank/hil/pump_model.hpp"
#include "tank/hil/sensor_model.hpp"

namespace tank::hil {

struct SimDriverParams {
  PlantParams plant{};
  SensorParams sensor{};
  PumpParams pump{};
  // A scenario file whose faults the driver plays (loaded by configure());
  // empty: none. Ignored when `scenario` is set.
  std::filesystem::path scenario_path;
  std::optional<config::Scenario> scenario;
  // The pump's own fail-safe: no command for this long and it stops
  // (plant.pump_timeout_ms, as tank-plant's drive does). Infinite: it holds.
  double pump_timeout_s{std::numeric_limits<double>::infinity()};
};

// The sim driver's parameters from tankd's configuration: the plant and the
// sensor from model.*, sim.*, control.pump_max_m3_s; sim.scenario resolved
// against the config file's folder.
SimDriverParams sim_driver_params_from(const config::Config& c);

class SimDriver final : public drivers::Driver, public drivers::FaultInjector {
 public:
  // Largest plant time one read() simulates.
  static constexpr double kMaxCatchUpS = 1.0;

  explicit SimDriver(SimDriverParams params);
  ~SimDriver() override = default;

  std::string_view name() const noexcept override { return "sim"; }

  // Loads the scenario, builds the plant, the schedules and the noise
  // generator. Throws DriverError naming what is wrong (the scenario file
  // and its problems, an invalid plant parameter), or when active.
  void configure() override;
  // Throws DriverError when not configured.
  void activate(std::int64_t now_ns) override;
  void deactivate(std::int64_t now_ns) noexcept override;

  // ok with a new sample; no_new_sample under sensor_silence (out unchanged);
  // unavailable when not active.
  drivers::DriverStatus read(std::int64_t now_ns, drivers::LevelSample& out) noexcept override;
  // ok; unavailable when not active (the pump flow is then unchanged).
  drivers::DriverStatus write(std::int64_t now_ns, const drivers::PumpCommand& cmd) noexcept override;
  drivers::DriverCounters counters() const noexcept override { return counters_; }
  // The pump's report measured by the last read(); unavailable when not active.
  drivers::DriverStatus read_pump_status(std::int64_t now_ns, drivers::PumpStatusSample& out) noexcept override;
  control::PumpStatusMode pump_status_mode() const noexcept override {
    return params_.pump.reports ? control::PumpStatusMode::required : control::PumpStatusMode::absent;
  }

  drivers::FaultInjector* fault_injector() noexcept override { return this; }
  // False when the injected-fault table is full (config::kMaxFaults) or the
  // window is not 0 <= start_s < end_s.
  bool inject_fault(std::int64_t now_ns, const config::FaultSpec& fault) noexcept override;
  void clear_faults() noexcept override { injected_.clear(); }
  // Scenario and injected faults active at the current plant time.
  drivers::FaultMask active_faults() const noexcept override;

  // --- Observers for tests and telemetry (NaN / 0 before configure()). ---
  bool configured() const noexcept { return plant_.has_value(); }
  bool active() const noexcept { return active_; }
  // Ground truth: the plant's level x(t), without noise or sensor faults.
  double true_level_m() const noexcept;
  // What the pump delivers since the last write(): the command's flow clamped
  // to [0, pump_max] when enabled and not in the safe state, else 0; 0 once
  // no write() came for pump_timeout_s.
  double delivered_flow_m3_s() const noexcept { return pump_flow_m3_s_; }
  // What reaches the tank in the last plant step: the pump flow tau earlier
  // (sim.input_delay_s).
  double inflow_m3_s() const noexcept;
  // cmd.flow_m3_s of the last accepted write() as given (may be NaN).
  double commanded_flow_m3_s() const noexcept { return commanded_flow_m3_s_; }
  double plant_time_s() const noexcept;
  // Reads whose catch-up was cut to kMaxCatchUpS, and the plant time dropped
  // by them in total (how far plant time is behind wall time).
  std::uint64_t plant_lag_events() const noexcept { return lag_events_; }
  double plant_lag_s() const noexcept;
  const FaultSchedule& scenario_faults() const noexcept { return scenario_faults_; }
  const FaultSchedule& injected_faults() const noexcept { return injected_; }

 private:
  FaultState faults_at(double t_s) const noexcept { return scenario_faults_.at(t_s) + injected_.at(t_s); }
  void advance_to(std::int64_t now_ns) noexcept;

  SimDriverParams params_;

  std::optional<Plant> plant_;
  std::optional<SensorModel> sensor_;
  std::optional<PumpModel> pump_;
  FaultSchedule scenario_faults_;
  FaultSchedule injected_;
  double step_s_{1.0e-3};
  std::uint64_t max_steps_per_read_{1};

  bool active_{false};
  std::int64_t t0_ns_{0};           // wall time of the last activate()
  std::uint64_t base_steps_{0};     // plant steps done before it
  std::uint64_t steps_{0};          // plant steps done in total
  std::uint64_t dropped_steps_{0};  // steps skipped since it (catch-up bound)
  std::uint64_t total_dropped_steps_{0};
  std::uint64_t lag_events_{0};

  double commanded_flow_m3_s_{0.0};
  double pump_flow_m3_s_{0.0};
  std::uint64_t pump_hold_steps_{0};   // pump_timeout_s in plant steps
  std::uint64_t pump_hold_until_{0};   // the wall step (from activate()) at which the pump stops
  std::uint32_t sequence_{0};
  // The pump's report taken at the last read(), not yet returned.
  drivers::PumpStatusSample pump_status_{};
  bool pump_status_new_{false};
  drivers::DriverCounters counters_{};
};

}  // namespace tank::hil
