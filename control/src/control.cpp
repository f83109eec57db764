// The control core is header-only so that one step inlines into the loop that
// schedules it; this unit checks that the headers stand alone and instantiates
// the tank's n = m = 1 case once.
#include "tank/control/controller.hpp"
#include "tank/control/delay_line.hpp"
#include "tank/control/laws.hpp"
#include "tank/control/tank_model.hpp"

namespace tank::control {
template class DelayLine<1>;
}  // namespace tank::control
