// The clocks, in nanoseconds as std::int64_t: one definition for the RT loop,
// the drivers' callers and the CAN plant node. CLOCK_MONOTONIC for deadlines
// and ages; CLOCK_REALTIME only to stamp what people read (telemetry `wall`).
#pragma once

#include <time.h>

#include <cerrno>
#include <cstdint>

namespace tank::sys {

inline constexpr std::int64_t kNsPerS = 1'000'000'000;

inline timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}

inline std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

inline std::int64_t realtime_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

// Sleeps until the absolute CLOCK_MONOTONIC time `t_ns` (an absolute deadline
// does not drift with the time spent working). Returns false when a signal
// interrupted the sleep (EINTR), so that the caller can check its stop flag
// or sleep again.
inline bool sleep_until_ns(std::int64_t t_ns) noexcept {
  const timespec ts = to_timespec(t_ns);
  return ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != EINTR;
}

// Sleeps for `ns` (relative; the test hook's deliberate stall).
inline void sleep_for_ns(std::int64_t ns) noexcept {
  const timespec ts = to_timespec(ns);
  ::clock_nanosleep(CLOCK_MONOTONIC, 0, &ts, nullptr);
}

}  // namespace tank::sys
