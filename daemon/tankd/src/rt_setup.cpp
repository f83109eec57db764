#include "tank/daemon/rt_setup.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace tank::daemon {

std::string RtOutcome::describe() const {
  std::string s;
  s += fifo ? "SCHED_FIFO granted" : std::string("SCHED_FIFO refused (") + std::strerror(fifo_errno) + ")";
  if (memory_locked) {
    s += ", memory locked";
  } else if (lock_errno == 0) {
    s += ", memory not locked (loop.lock_memory is false)";
  } else {
    s += std::string(", mlockall refused (") + std::strerror(lock_errno) + ")";
  }
  if (!pinned) s += std::string(", CPU pinning refused (") + std::strerror(pin_errno) + ")";
  return s;
}

void prefault_stack(std::size_t bytes) noexcept {
  // A volatile buffer the compiler cannot elide; one write per page.
  constexpr std::size_t kMax = 1024 * 1024;
  volatile unsigned char buf[kMax / 4];
  const std::size_t n = bytes < sizeof buf ? bytes : sizeof buf;
  for (std::size_t i = 0; i < n; i += 4096) buf[i] = 0;
}

RtOutcome apply_rt_settings(const RtRequest& req) noexcept {
  RtOutcome out;
  if (req.lock_memory) {
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      out.memory_locked = true;
    } else {
      out.lock_errno = errno;
    }
    prefault_stack();
  } else {
    out.memory_locked = false;
    out.lock_errno = 0;
  }
  if (req.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(req.cpu, &set);
    const int rc = ::pthread_setaffinity_np(::pthread_self(), sizeof set, &set);
    out.pinned = rc == 0;
    out.pin_errno = rc;
  } else {
    out.pinned = true;
  }
  sched_param sp{};
  sp.sched_priority = req.priority;
  const int rc = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &sp);
  out.fifo = rc == 0;
  out.fifo_errno = rc;
  return out;
}

}  // namespace tank::daemon
