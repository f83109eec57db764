// The babbling-node detector of the SocketCAN driver: a node that floods the
// level sensor's ID (a stuck transmitter, a misconfigured node, a test tool)
// is a fault of its own, not only a stream of CRC errors. Pure logic, fed once
// per cycle with what the driver's bounded drain took; no clock of its own,
// no I/O, no allocation.
//
// Two tests, either one starts an episode:
//   rate   the frames on the sensor's ID over a window of W = 10 sensor
//          periods (at least 100 ms) exceed factor x rate x elapsed + 2. The
//          2 frames of slack: a window can hold one frame more than elapsed x
//          rate by phase, and one more by jitter. `elapsed` is the time since
//          the window started, so a drain after a stall of the loop, which
//          takes the stall's frames at once, is judged over the stall too;
//          a window does not end at a drain that stopped at its bound, so
//          a backlog spread over several drains is judged as one.
//   bound  the drain stopped at its bound (max_rx_per_cycle) in K cycles in
//          a row: more frames on the received IDs than the drain takes. A
//          drain whose frames the kernel received no faster than the bus's
//          own traffic (is_backlog: their receive timestamps) is the backlog
//          a stall of tankd left queued (a 4 s SIGSTOP leaves some 800), not
//          a flood, and breaks the streak; without timestamps every drain at
//          the bound counts.
// An episode ends after a quiet span E = max(W, 500 ms) with neither: while
// babbling, each cycle at the bound, and each time the frames exceed a lower
// limit (1.5 x rate x elapsed + 2: back near the configured rate, hysteresis
// against a babbler hovering at the threshold), restart the span, so the
// episode ends E after the flood (and its backlog) is gone. E is at least
// 500 ms (50 sensor periods at 100 Hz) so that a babbler that pauses (a node
// in a reset loop, a flood tool short of CPU) does not switch the pump on in
// its pauses.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>

namespace tank::drivers {

enum class BabbleCause : std::uint8_t {
  none,   // never babbled
  rate,   // frames on the sensor's ID far above its rate
  bound,  // the drain bound hit K cycles in a row
};

inline const char* to_string(BabbleCause c) noexcept {
  switch (c) {
    case BabbleCause::none: return "none";
    case BabbleCause::rate: return "rate";
    case BabbleCause::bound: return "bound";
  }
  return "unknown";
}

struct BabbleParams {
  double sensor_rate_hz{100.0};   // plant.sensor_rate_hz: the rate the sensor is configured to send at
  double rate_factor{4.0};        // driver.socketcan.babble_rate_factor
  std::uint32_t bound_cycles{3};  // driver.socketcan.babble_bound_cycles (K)
};

class BabbleDetector {
 public:
  static constexpr double kWindowSensorPeriods = 10.0;
  static constexpr std::int64_t kMinWindowNs = 100'000'000;
  static constexpr double kSlackFrames = 2.0;
  static constexpr double kClearFactor = 1.5;  // an episode ends only back below this x the rate
  static constexpr std::int64_t kMinEndQuietNs = 500'000'000;
  // The received IDs that carry traffic at the sensor's rate: LevelSensor and
  // PumpStatus.
  static constexpr double kBacklogStreams = 2.0;

  explicit BabbleDetector(const BabbleParams& p) noexcept
      : p_(p),
        window_ns_(std::max<std::int64_t>(kMinWindowNs,
                                          static_cast<std::int64_t>(kWindowSensorPeriods / p.sensor_rate_hz * 1e9))),
        end_quiet_ns_(std::max(window_ns_, kMinEndQuietNs)) {}

  // Not babbling, a fresh window from `now_ns` (activation, reattach). The
  // episode count stays.
  void reset(std::int64_t now_ns) noexcept {
    babbling_ = false;
    window_start_ns_ = now_ns;
    window_frames_ = 0;
    window_first_rx_ns_ = std::numeric_limits<std::int64_t>::max();
    bound_streak_ = 0;
  }

  // Whether a drain that stopped at its bound took a backlog rather than a
  // flood: its `frames` were received (kernel timestamps) over `span_ns`, no
  // faster than kBacklogStreams x rate_factor x the sensor's rate, where a
  // flood beyond the drain's bound comes at least max_rx_per_cycle per
  // period (91 per 10 ms). That is what queues while tankd is stopped or
  // starved: the bus's own traffic at its own rate. False without stamps
  // (span 0): then every drain at the bound counts.
  bool is_backlog(std::uint64_t frames, std::int64_t span_ns) const noexcept {
    if (span_ns <= 0) return false;
    return static_cast<double>(frames) <=
           kBacklogStreams * p_.rate_factor * p_.sensor_rate_hz * static_cast<double>(span_ns) * 1e-9 + kSlackFrames;
  }

  // One drain: the frames on the sensor's ID it took (valid or not), whether
  // it stopped at its bound, and whether that drain took a backlog
  // (is_backlog), which does not count toward the bound test. Returns
  // babbling().
  //
  // `first_rx_ns`: when the kernel received the drain's first frame (its
  // timestamp; now_ns without frames or stamps). A window is judged over the
  // time since its start or since the first of its frames arrived, whichever
  // is longer: frames that reach the socket late in a burst (the kernel's
  // receive softirq starved by a real-time task: under a higher-priority
  // hog, vcan0 delivered a second's frames at once) came at the bus's own
  // rate, and a flood's frames are new.
  bool update(std::int64_t now_ns, std::uint64_t sensor_frames, bool bound_hit, bool backlog = false,
              std::int64_t first_rx_ns = std::numeric_limits<std::int64_t>::max()) noexcept {
    bound_streak_ = bound_hit && !backlog ? bound_streak_ + 1 : 0;
    window_frames_ += sensor_frames;
    if (sensor_frames > 0) window_first_rx_ns_ = std::min(window_first_rx_ns_, first_rx_ns);
    const std::int64_t elapsed_ns = now_ns - std::min(window_start_ns_, window_first_rx_ns_);
    // The limit grows with the elapsed time, so a flood exceeds it long
    // before the window is over.
    const bool over_rate = static_cast<double>(window_frames_) > limit_frames(elapsed_ns);
    if (!babbling_) {
      if (bound_streak_ >= p_.bound_cycles) {
        start(BabbleCause::bound, now_ns, elapsed_ns);
      } else if (over_rate) {
        start(BabbleCause::rate, now_ns, elapsed_ns);
      } else if (elapsed_ns >= window_ns_ && !bound_hit) {
        // Not at a cycle that left frames queued: they belong to this
        // window's time (the backlog after a stall of the loop).
        close_window(now_ns, elapsed_ns);
      }
      return babbling_;
    }
    // Babbling: a cycle at the bound or a rate above the clearing limit
    // restarts the quiet span that ends the episode.
    if (bound_hit || static_cast<double>(window_frames_) > clear_limit_frames(elapsed_ns)) {
      close_window(now_ns, elapsed_ns);
    } else if (elapsed_ns >= end_quiet_ns_) {
      babbling_ = false;
      close_window(now_ns, elapsed_ns);
    }
    return babbling_;
  }

  bool babbling() const noexcept { return babbling_; }
  BabbleCause cause() const noexcept { return cause_; }      // of the current or the last episode
  std::uint64_t events() const noexcept { return events_; }  // episodes started
  // Frames per second on the sensor's ID over the last window closed (at
  // the end of a window, at the start of an episode, or at a restart of its
  // quiet window).
  double window_rate_hz() const noexcept { return window_rate_hz_; }
  std::int64_t window_ns() const noexcept { return window_ns_; }
  // The quiet span that ends an episode.
  std::int64_t end_quiet_ns() const noexcept { return end_quiet_ns_; }
  // Frames on the sensor's ID a window of `elapsed_ns` may hold before an
  // episode starts, and while one lasts before its quiet window restarts.
  double limit_frames(std::int64_t elapsed_ns) const noexcept {
    return p_.rate_factor * p_.sensor_rate_hz * static_cast<double>(elapsed_ns) * 1e-9 + kSlackFrames;
  }
  double clear_limit_frames(std::int64_t elapsed_ns) const noexcept {
    return std::min(kClearFactor, p_.rate_factor) * p_.sensor_rate_hz * static_cast<double>(elapsed_ns) * 1e-9 +
           kSlackFrames;
  }

 private:
  void start(BabbleCause why, std::int64_t now_ns, std::int64_t elapsed_ns) noexcept {
    babbling_ = true;
    cause_ = why;
    ++events_;
    close_window(now_ns, elapsed_ns);
  }

  void close_window(std::int64_t now_ns, std::int64_t elapsed_ns) noexcept {
    if (elapsed_ns > 0)
      window_rate_hz_ = static_cast<double>(window_frames_) / (static_cast<double>(elapsed_ns) * 1e-9);
    window_start_ns_ = now_ns;
    window_frames_ = 0;
    window_first_rx_ns_ = std::numeric_limits<std::int64_t>::max();
  }

  BabbleParams p_;
  std::int64_t window_ns_;
  std::int64_t end_quiet_ns_;
  bool babbling_{false};
  BabbleCause cause_{BabbleCause::none};
  std::uint64_t events_{0};
  std::int64_t window_start_ns_{0};
  std::uint64_t window_frames_{0};
  std::int64_t window_first_rx_ns_{std::numeric_limits<std::int64_t>::max()};  // the window's first frame's arrival
  std::uint32_t bound_streak_{0};
  double window_rate_hz_{0.0};
};

}  // namespace tank::drivers
