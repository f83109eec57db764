// Histogram of durations with 1 us bins up to 20 ms (plus an overflow bin),
// written by one thread (the RT loop) and read by another. The writer uses
// relaxed loads and stores (no read-modify-write, no lock); the reader may
// see a histogram that is a few samples behind, never a torn count.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace tank::daemon {

struct LatencySummary {
  std::uint64_t count{0};
  double p50_us{0.0};
  double p99_us{0.0};
  double p999_us{0.0};
  double max_us{0.0};
  double mean_us{0.0};
};

class LatencyHistogram {
 public:
  static constexpr std::size_t kBins = 20001;  // [0, 20000] us; the last bin holds everything above

  // Writer side (one thread only).
  void record(std::int64_t ns) noexcept {
    const std::int64_t us = ns <= 0 ? 0 : ns / 1000;
    const std::size_t bin = us >= static_cast<std::int64_t>(kBins - 1) ? kBins - 1 : static_cast<std::size_t>(us);
    bins_[bin].store(bins_[bin].load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    if (ns > max_ns_.load(std::memory_order_relaxed)) max_ns_.store(ns, std::memory_order_relaxed);
    sum_ns_.store(sum_ns_.load(std::memory_order_relaxed) + (ns > 0 ? ns : 0), std::memory_order_relaxed);
    count_.store(count_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  // Reader side (any thread).
  LatencySummary summary() const noexcept;
  std::uint64_t count() const noexcept { return count_.load(std::memory_order_acquire); }
  // The raw distribution, for benchmarks that compute their own percentiles
  // (e.g. exactly as from cyclictest's 1 us histogram): samples in [bin, bin
  // + 1) us, the last bin holding everything from 20000 us up.
  std::uint64_t bin_count(std::size_t bin) const noexcept {
    return bin < kBins ? bins_[bin].load(std::memory_order_relaxed) : 0;
  }
  std::int64_t max_ns() const noexcept { return max_ns_.load(std::memory_order_relaxed); }

 private:
  std::array<std::atomic<std::uint64_t>, kBins> bins_{};
  std::atomic<std::int64_t> max_ns_{0};
  std::atomic<std::int64_t> sum_ns_{0};
  std::atomic<std::uint64_t> count_{0};
};

}  // namespace tank::daemon
