// A count reported at most once per window, and never held back for good: a
// count that arrives inside the window is reported when the window ends
// (poll() on the I/O thread's tick), not only when a later one arrives.
// Without that, a 3 s stall 2 s after a 1-cycle overrun was never logged.
// Pure (time is passed in), so the windows are tested in simulated time.
#pragma once

#include <cstdint>
#include <optional>

namespace tank::daemon {

class WindowedCount {
 public:
  struct Report {
    std::uint64_t count{0};    // what accumulated since the last report
    std::int64_t since_ns{0};  // time since the last report (0 for the first report)
    bool first{false};         // the first report ever
  };

  explicit WindowedCount(std::int64_t window_ns) noexcept : window_ns_(window_ns) {}

  // Adds `count` at `now_ns`; reports at once when no report was made in the
  // last window, else holds it.
  std::optional<Report> add(std::uint64_t count, std::int64_t now_ns) noexcept {
    held_ += count;
    if (!reported_ || now_ns - last_ns_ >= window_ns_) return take(now_ns);
    return std::nullopt;
  }

  // Reports what is held once its window has ended.
  std::optional<Report> poll(std::int64_t now_ns) noexcept {
    if (held_ > 0 && reported_ && now_ns - last_ns_ >= window_ns_) return take(now_ns);
    return std::nullopt;
  }

  // Reports what is held now, window or not (at the stop).
  std::optional<Report> flush(std::int64_t now_ns) noexcept {
    if (held_ > 0) return take(now_ns);
    return std::nullopt;
  }

  std::uint64_t held() const noexcept { return held_; }

 private:
  Report take(std::int64_t now_ns) noexcept {
    Report r{held_, reported_ ? now_ns - last_ns_ : 0, !reported_};
    held_ = 0;
    last_ns_ = now_ns;
    reported_ = true;
    return r;
  }

  std::int64_t window_ns_;
  std::int64_t last_ns_{0};
  std::uint64_t held_{0};
  bool reported_{false};
};

}  // namespace tank::daemon
