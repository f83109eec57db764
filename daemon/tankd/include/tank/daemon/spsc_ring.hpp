// Lock-free single-producer single-consumer ring of trivially copyable
// values. The RT thread is the producer of telemetry and events and the
// consumer of commands; neither side ever blocks, locks or allocates after
// construction. A full ring refuses the push (the caller counts the loss).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <stdexcept>
#include <type_traits>

namespace tank::daemon {

template <class T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "SpscRing holds trivially copyable values");

 public:
  // capacity is rounded up to a power of two.
  explicit SpscRing(std::size_t capacity) {
    if (capacity < 2) throw std::invalid_argument("SpscRing capacity must be >= 2");
    std::size_t c = 1;
    while (c < capacity) c <<= 1U;
    mask_ = c - 1;
    slots_ = std::make_unique<T[]>(c);
  }

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  std::size_t capacity() const noexcept { return mask_ + 1; }

  // Producer side.
  bool push(const T& v) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ > mask_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ > mask_) return false;
    }
    slots_[head & mask_] = v;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side.
  bool pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = slots_[tail & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Approximate, for monitoring.
  std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }

 private:
  static constexpr std::size_t kLine = 64;
  alignas(kLine) std::atomic<std::size_t> head_{0};
  std::size_t tail_cache_{0};  // producer's view of tail
  alignas(kLine) std::atomic<std::size_t> tail_{0};
  std::size_t head_cache_{0};  // consumer's view of head
  alignas(kLine) std::size_t mask_{0};
  std::unique_ptr<T[]> slots_;
};

}  // namespace tank::daemon
