// The one configuration of tankd and tank-sim (config/tankd.json), the
// scenario files (config/scenarios/*.json) and the experiment files
// (config/experiments/*.json), as plain structs.
//
// Loading validates everything at once: a ConfigError carries every problem,
// each naming its key path and the value found, e.g.
//   model.tank_area_m2 must be > 0, got -1
// Unknown keys are errors, so a typo never passes silently.
//
// Every key is a row of the key table (tank/config/keys.hpp), which the
// reader walks and the docs, man page and JSON Schema are generated from.
// The member initialisers below are the defaults: the table reads them from
// a default-constructed Config, so they are stated here and nowhere else.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "tank/config/experiment.hpp"
#include "tank/config/faults.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/diagnosis_types.hpp"
#include "tank/control/tank_model.hpp"

namespace tank::config {

struct ModelConfig {
  control::TankModelParams tank{};
  double delay_s{2.0};  // d: state delay of the coil
};

// sim.plant_model: model keys that the simulated plant takes instead of
// model.* (absent: the model's), so that the controller's model and the plant
// can differ (robustness to model error). The controller always uses model.*.
struct PlantModelOverride {
  std::optional<double> tank_area_m2;
  std::optional<double> outlet_area_m2;
  std::optional<std::array<double, 3>> inlet_gain_coeffs;
  std::optional<double> gravity_m_s2;
  std::optional<double> delay_s;
};

struct SimConfig {
  double x0_m{0.0};            // initial level (and the initial function phi)
  double input_delay_s{0.0};   // tau: pipe dead time between pump command and inflow
  double sensor_noise_m{0.0};  // standard deviation of additive Gaussian noise
  double flow_noise_m3_s{0.0};  // the pump's reported flow: standard deviation of its Gaussian noise
  std::uint64_t seed{1};       // noise generator seed
  double step_s{1.0e-3};       // integration step of the simulated plant
  // tankd's sim driver: scenario file whose faults it plays (relative paths
  // are relative to the config file's folder); empty = none.
  std::string scenario;
  PlantModelOverride plant_model{};
};

// tankd's real-time loop.
struct LoopConfig {
  double period_ms{10.0};
  int rt_priority{80};     // SCHED_FIFO priority, 1..99
  int cpu{-1};             // pin the RT thread to this CPU; -1 = no pinning
  bool lock_memory{true};  // mlockall + prefaulted stack
  bool test_hooks{false};  // accept the test-only `stall_loop` command
};

struct SafetyConfig {
  double level_high_high_m{0.6};  // at or above: flow 0 (overflow protection)
  double sensor_timeout_ms{100.0};
  std::uint32_t recovery_samples{10};  // good samples in a row before leaving a sensor-fault state
};

enum class DriverType : std::uint8_t { sim, socketcan };

// The rig's CAN frames (classic CAN, 11-bit IDs) and the SocketCAN socket.
struct SocketCanConfig {
  std::string interface{"can0"};
  std::uint32_t level_sensor_id{0x110};  // LevelSensor, sensor -> tankd
  std::uint32_t pump_command_id{0x210};  // PumpCommand, tankd -> pump
  std::uint32_t pump_status_id{0x211};   // PumpStatus, pump -> tankd (optional)
  std::uint32_t rcvbuf_bytes{262144};
  std::uint32_t sndbuf_bytes{65536};
  double reattach_interval_ms{500.0};    // how often a lost interface is looked for again
  std::uint32_t bitrate_bps{500000};     // the bus's bit rate (set on the interface, not by tankd)
  std::uint32_t max_rx_per_cycle{0};     // frames one cycle takes at most; 0 = derived (tank/config/can_bus.hpp)
  double babble_rate_factor{4.0};        // frames on the sensor's ID above this x plant.sensor_rate_hz: babbling
  std::uint32_t babble_bound_cycles{3};  // cycles in a row at max_rx_per_cycle: babbling
  // Whether the rig's pump sends PumpStatus (names: control::kPumpStatusModes).
  control::PumpStatusMode pump_status{control::PumpStatusMode::optional};
};

struct DriverConfig {
  DriverType type{DriverType::sim};
  SocketCanConfig socketcan{};
};

// diagnosis.sensor_noise_m and diagnosis.flow_noise_m3_s as the file gives
// them: absent, Config::diagnosis takes sim.sensor_noise_m and
// sim.flow_noise_m3_s (the simulated rig's declared noise) when the file is
// read.
struct DiagnosisNoiseKeys {
  std::optional<double> sensor_noise_m;
  std::optional<double> flow_noise_m3_s;
};

// tank-plant, the CAN node that plays the rig on a HIL bench.
struct PlantNodeConfig {
  double sensor_rate_hz{100.0};   // LevelSensor frames per second (tankd's babbling detector expects it too)
  double pump_timeout_ms{250.0};  // no valid PumpCommand for this long: the pump stops
  // The simulated rigs' pump reports its delivered flow (tank-plant sends
  // PumpStatus; tank-sim and the sim driver measure it).
  bool pump_reports_flow{true};
};

struct TelemetryConfig {
  std::string socket{"/run/tankd/telemetry.sock"};
  double rate_hz{100.0};                     // <= the loop rate
  std::uint32_t max_clients{64};
  std::uint32_t client_buffer_bytes{262144};  // per client; a client that lets it fill is dropped
  std::uint32_t max_clients_per_uid{16};      // one user's connections at once (root and monitor.user exempt)
  std::uint32_t reserved_clients{8};          // of max_clients, kept for root and monitor.user
};

// The command socket and the limits commands are held to (the control.* keys
// that are not law parameters).
struct CommandConfig {
  std::string socket{"/run/tankd/control.sock"};
  double setpoint_min_m{0.05};
  double setpoint_max_m{0.55};
  std::vector<std::uint32_t> allowed_uids{0};
  // Absent: the daemon's own group.
  std::optional<std::vector<std::uint32_t>> allowed_gids;
};

// tank-monitor: the read-only companion daemon that turns tankd's telemetry
// into Prometheus metrics and a live dashboard over HTTP (docs/monitoring.md).
struct MonitorConfig {
  // HOST:PORT with a numeric IPv4 address or a bracketed IPv6 one
  // ("[::1]:9478"); port 0 lets the kernel choose (tests).
  std::string listen{"127.0.0.1:9478"};
  double events_hz{10.0};                // GET /events rate (decimated telemetry)
  std::uint32_t max_clients{16};         // GET /events clients at once
  double window_s{300.0};                // the dashboard's window, replayed to a new client
  std::uint32_t max_connections{1024};   // HTTP connections at once (idle ones included)
  double idle_timeout_s{10.0};           // a connection without traffic for this long is closed
  std::uint32_t max_connections_per_ip{64};  // of max_connections, from one client address
  double header_timeout_s{5.0};          // a request's headers not complete this long after it began: closed
  // The system user tank-monitor runs as (systemd/tank-monitor.service's
  // User=): tankd resolves it at start and keeps telemetry slots for it.
  std::string user{"tank-monitor"};
};

// experiment.*: what tankd may do when it runs an experiment on the live rig
// (tankctl experiment run).
struct ExperimentConfig {
  // On a driver that does not simulate the plant, an experiment's faults
  // are emulated by tankd (the pump command scaled or offset, the level
  // reading offset) only when this is true.
  bool allow_fault_emulation{false};
};

// A listening address as monitor.listen and tank-monitor --listen give it.
struct ListenAddress {
  std::string host;  // the numeric address, without brackets
  std::uint16_t port{0};
  bool ipv6{false};
};
// "127.0.0.1:9478", "[::1]:9478", "0.0.0.0:0"; nothing for anything else
// (names such as localhost included: the address is bound as written).
std::optional<ListenAddress> parse_listen_address(std::string_view text);

struct Config {
  ModelConfig model{};
  control::ControllerParams control{};
  SimConfig sim{};
  LoopConfig loop{};
  SafetyConfig safety{};
  DriverConfig driver{};
  TelemetryConfig telemetry{};
  CommandConfig commands{};
  PlantNodeConfig plant{};
  MonitorConfig monitor{};
  ExperimentConfig experiment{};
  // The fault diagnosis's declarations and reactions (diagnosis.*). Its
  // pump_status is not a key: whoever builds the diagnosis sets it from the
  // driver (Driver::pump_status_mode()).
  control::DiagnosisConfig diagnosis{};
  DiagnosisNoiseKeys diagnosis_noise{};
  std::filesystem::path origin_dir{};  // folder of the config file, for relative paths
};

// The simulated plant's model: model.* with sim.plant_model's keys applied.
ModelConfig plant_model(const Config& c);

class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(std::vector<std::string> problems);
  const std::vector<std::string>& problems() const noexcept { return problems_; }

 private:
  std::vector<std::string> problems_;
};

// Parse and validate a whole config from JSON text. `origin` names the source
// in syntax errors (a file name). Throws ConfigError.
Config parse_config(std::string_view json_text, std::string_view origin = "config");

// Parse a scenario; its `overrides` are applied onto `base_json_text` (the
// config's JSON text) before validation. Returns the resulting config and the
// scenario. Throws ConfigError.
struct Run {
  Config config;
  Scenario scenario;
};
Run parse_run(std::string_view config_text, std::string_view config_origin, std::string_view scenario_text,
              std::string_view scenario_origin);

// Parse an experiment (config/experiments/*.json): a scenario (its
// overrides applied onto the config as parse_run does) plus its schedule,
// `setpoint` and `mode`, validated against the resulting config (each
// setpoint within its control.setpoint_min_m..setpoint_max_m). Any scenario
// file is a valid experiment, with an empty schedule. Throws ConfigError.
struct ExperimentRun : Run {
  Experiment experiment;
  // The bytes the config and the experiment were read from (load_experiment;
  // a run's manifest hashes and copies these very bytes).
  std::string config_text;
  std::string experiment_text;
};
ExperimentRun parse_experiment(std::string_view config_text, std::string_view config_origin,
                               std::string_view experiment_text, std::string_view experiment_origin);

// Parse an experiment for a running tankd (tankctl experiment run): the same
// reader as parse_experiment, its schedule judged against `running`, the
// configuration the daemon runs (its setpoint limits), not a config file.
// tankd runs on its running configuration, so a non-empty `overrides` is a
// problem naming `overrides` (such an experiment is for tank-sim), and so is
// a non-empty `bus_faults` (tank-plant plays those, not tankd). Whether the
// faults can be played is the daemon's to judge (it knows its driver).
// Throws ConfigError.
struct LiveExperiment {
  Scenario scenario;
  Experiment experiment;
};
LiveExperiment parse_live_experiment(const Config& running, std::string_view experiment_text,
                                     std::string_view experiment_origin);

// Parse one fault object as in a scenario's `faults` list; `path` prefixes
// the key paths of problems. Throws ConfigError.
FaultSpec parse_fault(std::string_view json_text, std::string_view path = "fault");

// File helpers: read the file (a read failure is a ConfigError naming it).
std::string read_text_file(const std::filesystem::path& path);
Config load_config(const std::filesystem::path& config_path);
Run load_run(const std::filesystem::path& config_path, const std::optional<std::filesystem::path>& scenario_path);
// load_run for an experiment file (its name defaults to the file's stem too).
ExperimentRun load_experiment(const std::filesystem::path& config_path, const std::filesystem::path& experiment_path);
// load_experiment for a command-line tool, as load_run_reporting.
std::optional<ExperimentRun> load_experiment_reporting(std::string_view program, const std::string& config_path,
                                                       const std::string& experiment_path);
// load_run for a command-line tool: on a ConfigError prints every problem as
// "PROGRAM: problem" on stderr and returns nothing (the caller exits 78).
std::optional<Run> load_run_reporting(std::string_view program, const std::string& config_path,
                                      const std::string& scenario_path_or_empty);
// A path from the config (e.g. sim.scenario), relative to the config's folder.
std::filesystem::path resolve_path(const Config& c, const std::string& path);

}  // namespace tank::config
