// Real-time setup of the calling thread: SCHED_FIFO, memory locking, a
// prefaulted stack, CPU pinning. Each step reports what it got: the daemon
// says so once, loudly, and publishes "rt": false when refused.
#pragma once

#include <string>

namespace tank::daemon {

struct RtRequest {
  int priority{80};
  int cpu{-1};
  bool lock_memory{true};
};

struct RtOutcome {
  bool fifo{false};           // SCHED_FIFO granted
  bool memory_locked{false};  // mlockall succeeded
  bool pinned{false};         // affinity set (or not requested)
  int fifo_errno{0};
  int lock_errno{0};
  int pin_errno{0};
  std::string describe() const;
};

// Applies `req` to the calling thread. Never throws; the outcome says what failed.
RtOutcome apply_rt_settings(const RtRequest& req) noexcept;

// Touches `bytes` of stack so the loop never page-faults on it.
void prefault_stack(std::size_t bytes = 256 * 1024) noexcept;

}  // namespace tank::daemon
