// What a run records of the build that made it (an experiment's manifest):
// the version (TANK_VERSION) and the source tree's git description, taken at
// build time ("unknown" outside a git checkout; "-dirty" with local changes).
#pragma once

namespace tank::sys {

const char* git_description() noexcept;

}  // namespace tank::sys
