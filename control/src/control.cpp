// The control core is header-only so that one step inlines into the loop that
// schedules it; this unit checks that the headers stand alone and instantiates
// the tank's n = m = 1 case once.
#include "tank/control/active_ftc.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/controller_cycle.hpp"
#include "tank/control/delay_line.hpp"
#include "tank/control/fault_detector.hpp"
#include "tank/control/laws.hpp"
#include "tank/control/observer.hpp"
#include "tank/control/predictor.hpp"
#include "tank/control/ring.hpp"
#include "tank/control/tank_model.hpp"

namespace tank::control {
template class DelayLine<1>;
template class Ring<1>;
template class WindowSum<1>;
template class ExtendedStateObserver<1>;
template class DeadTimePredictor<1>;
}  // namespace tank::control
