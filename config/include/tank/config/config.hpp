// The one configuration of tankd and tank-sim (config/tankd.json) and the
// scenario files (config/scenarios/*.json), as plain structs.
//
// Loading validates everything at once: a ConfigError carries every problem,
// each naming its key path and the value found, e.g.
//   model.tank_area_m2 must be > 0, got -1
// Unknown keys are errors, so a typo never passes silently.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "tank/control/controller.hpp"
#include "tank/control/tank_model.hpp"

namespace tank::config {

struct ModelConfig {
  control::TankModelParams tank{};
  double delay_s{2.0};  // d: state delay of the coil
};

struct SimConfig {
  double x0_m{0.0};            // initial level (and the initial function phi)
  double input_delay_s{0.0};   // tau: pipe dead time between pump command and inflow
  double sensor_noise_m{0.0};  // standard deviation of additive Gaussian noise
  std::uint64_t seed{1};       // noise generator seed
  double step_s{1.0e-3};       // integration step of the simulated plant
};

struct Config {
  ModelConfig model{};
  control::ControllerParams control{};
  SimConfig sim{};
};

enum class FaultType : std::uint8_t { loss_of_effectiveness, leak, additive };

const char* to_string(FaultType t) noexcept;

// One fault, active for start_s <= t < end_s.
struct FaultSpec {
  FaultType type{FaultType::loss_of_effectiveness};
  double start_s{0.0};
  double end_s{std::numeric_limits<double>::infinity()};
  double alpha{1.0};           // loss_of_effectiveness: remaining effectiveness, (0, 1]
  double area_m2{0.0};         // leak: S_o2
  double amplitude_m3_s{0.0};  // additive: F amplitude
  double period_s{0.0};        // additive: 0 = constant F, else F = A sin(2 pi (t - start) / period)

  bool active_at(double t_s) const noexcept { return t_s >= start_s && t_s < end_s; }
};

struct Scenario {
  std::string name;
  double duration_s{150.0};
  std::vector<FaultSpec> faults;
};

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

// Parse one fault object as in a scenario's `faults` list; `path` prefixes
// the key paths of problems. Throws ConfigError.
FaultSpec parse_fault(std::string_view json_text, std::string_view path = "fault");

// File helpers: read the file (a read failure is a ConfigError naming it).
std::string read_text_file(const std::filesystem::path& path);
Config load_config(const std::filesystem::path& config_path);
Run load_run(const std::filesystem::path& config_path, const std::optional<std::filesystem::path>& scenario_path);

}  // namespace tank::config
