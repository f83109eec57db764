#include "tank/hil/plant_state_file.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "tank/sys/clock.hpp"

namespace tank::hil {

namespace {

constexpr const char* kFormat = "tank-plant state 1";

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw std::invalid_argument("state file " + path + ": " + what);
}

// The plant's step and delays must be the saved one's: the histories are per step.
void require_same(const std::string& path, const char* key, double saved, double now) {
  if (std::abs(saved - now) > 1e-12 * std::max(1.0, std::abs(now))) {
    std::ostringstream o;
    o << key << " is " << saved << ", this plant's is " << now << " (remove the file to start at sim.x0_m)";
    bad(path, o.str());
  }
}

}  // namespace

std::string current_boot_id() {
  std::ifstream in("/proc/sys/kernel/random/boot_id");
  std::string id;
  std::getline(in, id);
  return id;
}

SavedPlant saved_now(const Plant& plant) {
  SavedPlant s;
  s.state = plant.state();
  s.step_s = plant.params().step_s;
  s.delay_s = plant.params().delay_s;
  s.input_delay_s = plant.params().input_delay_s;
  s.end_monotonic_ns = sys::monotonic_ns();
  s.boot_id = current_boot_id();
  return s;
}

std::optional<SavedPlant> read_plant_state(const std::string& path, const PlantParams& params) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec) && !ec) return std::nullopt;
  std::ifstream in(path);
  if (!in) bad(path, std::strerror(errno));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    bad(path, std::string("not JSON: ") + e.what());
  }
  SavedPlant s;
  try {
    if (j.at("format").get<std::string>() != kFormat) {
      bad(path, "format is " + j.at("format").dump() + ", expected \"" + kFormat + "\"");
    }
    s.step_s = j.at("step_s").get<double>();
    s.delay_s = j.at("delay_s").get<double>();
    s.input_delay_s = j.at("input_delay_s").get<double>();
    s.end_monotonic_ns = j.at("end_monotonic_ns").get<std::int64_t>();
    s.boot_id = j.at("boot_id").get<std::string>();
    s.state.level_history_m = j.at("level_history_m").get<std::vector<double>>();
    s.state.pipe_history_m3_s = j.at("pipe_history_m3_s").get<std::vector<std::array<double, 2>>>();
  } catch (const nlohmann::json::exception& e) {
    bad(path, e.what());
  }
  require_same(path, "step_s", s.step_s, params.step_s);
  require_same(path, "delay_s", s.delay_s, params.delay_s);
  require_same(path, "input_delay_s", s.input_delay_s, params.input_delay_s);
  const std::string boot = current_boot_id();
  if (s.boot_id != boot) {
    bad(path, "written in another boot (boot_id " + s.boot_id + ", this one " + boot +
                  "): the time the tank stood is not known (remove the file to start at sim.x0_m)");
  }
  return s;
}

void write_plant_state(const std::string& path, const SavedPlant& saved) {
  nlohmann::json j;
  j["format"] = kFormat;
  j["step_s"] = saved.step_s;
  j["delay_s"] = saved.delay_s;
  j["input_delay_s"] = saved.input_delay_s;
  j["end_monotonic_ns"] = saved.end_monotonic_ns;
  j["boot_id"] = saved.boot_id;
  j["level_history_m"] = saved.state.level_history_m;
  j["pipe_history_m3_s"] = saved.state.pipe_history_m3_s;
  const std::string tmp = path + ".tmp";
  auto fail = [&](const char* what) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error(std::string("cannot ") + what + " state file " + path + ": " + std::strerror(err));
  };
  std::FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) fail("create");
  const std::string text = j.dump() + "\n";
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool flushed = std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  if (std::fclose(f) != 0 || !written || !flushed) fail("write");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("rename");
}

}  // namespace tank::hil
