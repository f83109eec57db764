// SchedulePlayer is header-only (it inlines into the RT loop and the
// simulator's step); this unit checks that the header stands on its own.
#include "tank/experiment/schedule_player.hpp"
