// The exit codes of every tankd binary (tankd, tankctl, tank-sim, tank-plant):
// sysexits.h where one fits, so that systemd units and scripts can match them
// (tankd.service: RestartPreventExitStatus=78 is EX_CONFIG).
#pragma once

#include <sysexits.h>

namespace tank::sys {

enum ExitCode : int {
  kExitOk = 0,
  kExitRefused = 1,                   // tankctl: tankd refused the command
  kExitRunFailed = 1,                 // an experiment run failed (a fault never took effect, an abort)
  kExitUsage = 2,                     // bad command line (as CLI11 and getopt tools)
  kExitUnavailable = EX_UNAVAILABLE,  // 69: driver/CAN interface/tankd not available
  kExitSoftware = EX_SOFTWARE,        // 70: internal error
  kExitCantCreate = EX_CANTCREAT,     // 73: a socket or output file cannot be created
  kExitIo = EX_IOERR,                 // 74: I/O error
  kExitNoPerm = EX_NOPERM,            // 77: permission denied
  kExitConfig = EX_CONFIG,            // 78: configuration or scenario error
};

}  // namespace tank::sys
