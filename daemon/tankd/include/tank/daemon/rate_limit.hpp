// A count reported at most once per window, and never held back for good: a
// count that arrives inside the window is reported when the window ends
// (poll() on the I/O thread's tick), not only when a later one arrives.
// Without that, a 3 s stall 2 s after a 1-cycle overrun was never logged.
// Pure (time is passed in), so the windows are tested in simulated time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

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

// The command log's budget per source: at most `burst` entries per window
// from one key (a peer's uid); the ones beyond are not logged but counted,
// and the count is reported once that source's window has ended (poll() on
// the tick, or its next entry). So a flood of commands from one user stays
// far below journald's rate limit (RateLimitBurst= per service: past it
// journald drops every entry of tankd, safety transitions included) and the
// others' entries still come through. Safety transitions and fault events
// do not go through this. At most `max_sources` keys are tracked: further
// keys share one entry (key kOtherSources), so the table stays bounded.
// Pure (time is passed in).
class SourceLogLimiter {
 public:
  static constexpr std::uint64_t kOtherSources = UINT64_MAX;

  struct Suppressed {
    std::uint64_t key{0};
    std::uint64_t count{0};    // entries not logged
    std::int64_t window_ns{0}; // the window they fell in
  };

  SourceLogLimiter(std::size_t burst, std::int64_t window_ns, std::size_t max_sources) noexcept
      : burst_(burst), window_ns_(window_ns), max_sources_(max_sources < 2 ? 2 : max_sources) {}

  // Whether an entry from `key` may be logged now. `report` is set when the
  // key's previous window ended with suppressed entries (log it first).
  bool admit(std::uint64_t key, std::int64_t now_ns, std::optional<Suppressed>& report) {
    Source& s = source(key, now_ns);
    report = roll(s, now_ns);
    if (s.logged < burst_) {
      ++s.logged;
      return true;
    }
    ++s.suppressed;
    return false;
  }

  // The summaries of windows that have ended, each once.
  template <typename Report>
  void poll(std::int64_t now_ns, Report&& report) {
    for (Source& s : sources_) {
      if (auto r = roll(s, now_ns)) report(*r);
    }
  }

  // Every count held, window ended or not (at the stop).
  template <typename Report>
  void flush(std::int64_t now_ns, Report&& report) {
    for (Source& s : sources_) {
      if (s.suppressed > 0) report(Suppressed{s.key, s.suppressed, now_ns - s.start_ns});
      s.suppressed = 0;
    }
  }

  std::size_t burst() const noexcept { return burst_; }
  std::int64_t window_ns() const noexcept { return window_ns_; }
  std::size_t sources() const noexcept { return sources_.size(); }

 private:
  struct Source {
    std::uint64_t key;
    std::int64_t start_ns;
    std::size_t logged;
    std::uint64_t suppressed;
  };

  Source& source(std::uint64_t key, std::int64_t now_ns) {
    for (Source& s : sources_) {
      if (s.key == key) return s;
    }
    // A source whose window ended with nothing held is forgotten first.
    for (Source& s : sources_) {
      if (s.key != kOtherSources && s.suppressed == 0 && now_ns - s.start_ns >= window_ns_) {
        s = Source{key, now_ns, 0, 0};
        return s;
      }
    }
    if (sources_.size() + 1 < max_sources_ || (sources_.size() + 1 == max_sources_ && key == kOtherSources)) {
      sources_.push_back(Source{key, now_ns, 0, 0});
      return sources_.back();
    }
    if (key == kOtherSources) return sources_.back();  // max_sources_ < 1: share the last
    return source(kOtherSources, now_ns);
  }

  // Ends `s`'s window when it is over; returns what it suppressed.
  std::optional<Suppressed> roll(Source& s, std::int64_t now_ns) const {
    if (now_ns - s.start_ns < window_ns_) return std::nullopt;
    std::optional<Suppressed> r;
    if (s.suppressed > 0) r = Suppressed{s.key, s.suppressed, now_ns - s.start_ns};
    s.start_ns = now_ns;
    s.logged = 0;
    s.suppressed = 0;
    return r;
  }

  std::size_t burst_;
  std::int64_t window_ns_;
  std::size_t max_sources_;
  std::vector<Source> sources_;
};

// The command log's budget (per peer uid) and the table's bound.
inline constexpr std::size_t kCommandLogBurst = 20;
inline constexpr std::int64_t kCommandLogWindowNs = 10'000'000'000;
inline constexpr std::size_t kCommandLogSources = 64;

}  // namespace tank::daemon
