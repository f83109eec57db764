// tank-plant's state file: the water of a tank whose node is restarted.
//
// A rig's node can restart; its tank's water does not: it goes on draining
// while no node runs. tank-plant --state FILE writes the plant's water state
// (hil::PlantState), the step, delays and the CLOCK_MONOTONIC instant it
// stopped when it ends, and a tank-plant started with the same FILE resumes
// from it and coasts over the time between (Plant::coast). CLOCK_MONOTONIC
// restarts at boot, so a file of another boot (its boot_id) is refused: the
// time the tank stood is not known.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "tank/hil/plant.hpp"

namespace tank::hil {

struct SavedPlant {
  PlantState state;
  double step_s{0.0};
  double delay_s{0.0};
  double input_delay_s{0.0};
  std::int64_t end_monotonic_ns{0};  // CLOCK_MONOTONIC when the plant stopped
  std::string boot_id;               // /proc/sys/kernel/random/boot_id then
};

// This boot's id (/proc/sys/kernel/random/boot_id), empty if unreadable.
std::string current_boot_id();

// `plant`'s water state now, stamped with this instant and this boot.
SavedPlant saved_now(const Plant& plant);

// The saved plant in `path`; nullopt when there is no such file. Throws
// std::invalid_argument naming the file and the field that is missing or
// wrong, or a plant (its step, delays) or boot that is not `params`' / this
// one's.
std::optional<SavedPlant> read_plant_state(const std::string& path, const PlantParams& params);

// Writes `saved` to `path` whole or not at all (a temporary file renamed over
// it). Throws std::runtime_error naming the file and errno's text.
void write_plant_state(const std::string& path, const SavedPlant& saved);

}  // namespace tank::hil
