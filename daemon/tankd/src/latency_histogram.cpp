#include "tank/daemon/latency_histogram.hpp"

#include <algorithm>

namespace tank::daemon {

LatencySummary LatencyHistogram::summary() const noexcept {
  LatencySummary s;
  std::uint64_t total = 0;
  for (const auto& b : bins_) total += b.load(std::memory_order_relaxed);
  s.count = total;
  if (total == 0) return s;
  const double max_us = static_cast<double>(max_ns_.load(std::memory_order_relaxed)) / 1000.0;
  s.max_us = max_us;
  s.mean_us = static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) / 1000.0 /
              static_cast<double>(std::max<std::uint64_t>(count_.load(std::memory_order_relaxed), 1));
  // The smallest bin b such that at least q of the samples are <= b; reported
  // as the bin's upper edge (b + 1 us), capped by the true maximum.
  auto quantile = [&](double q) {
    const auto need = static_cast<std::uint64_t>(q * static_cast<double>(total) + 0.999999);
    std::uint64_t seen = 0;
    for (std::size_t b = 0; b < kBins; ++b) {
      seen += bins_[b].load(std::memory_order_relaxed);
      if (seen >= need) return std::min(static_cast<double>(b + 1), max_us);
    }
    return max_us;
  };
  s.p50_us = quantile(0.50);
  s.p99_us = quantile(0.99);
  s.p999_us = quantile(0.999);
  return s;
}

}  // namespace tank::daemon
