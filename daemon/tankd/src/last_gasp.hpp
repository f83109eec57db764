// tankd's last gasp: on a fatal signal (the service watchdog's SIGABRT,
// SIGSEGV, SIGBUS, SIGILL, SIGFPE) the armed driver sends the pump its safe
// state once (Driver::emergency_stop, async-signal-safe), and the signal then
// ends tankd as it would have (its default action: a core dump, the status
// systemd reports). Without it the pump would run on its last command until
// its own timeout. SIGKILL cannot be caught: there the pump's timeout is the
// only bound.
#pragma once

#include "tank/drivers/driver.hpp"

namespace tank::daemon::last_gasp {

// Installs the handlers (once per process); false (errno set) on failure.
bool install() noexcept;
// The driver whose emergency_stop() a fatal signal calls; nullptr: none.
// Armed once the driver is active, disarmed before it is destroyed.
void arm(drivers::Driver* driver) noexcept;

}  // namespace tank::daemon::last_gasp
