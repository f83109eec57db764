// Delay line that yields x(t - d) from a uniformly sampled history.
//
// The paper's delayed system (eq. 1) needs xd(t) = x(t - d) with the initial
// function phi on [-d, 0]. Here phi is the constant first sample (the
// controller cannot know the level before it starts measuring). A delay that
// is not a whole number of steps is linearly interpolated between the two
// neighbouring samples.
//
// The line is a view over storage owned by the caller: control/ allocates
// nothing. `required_capacity()` says how many slots to give it.
#pragma once

#include <cmath>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>

#include "tank/control/types.hpp"

namespace tank::control {

template <int N>
class DelayLine {
 public:
  using Vector = Vec<N>;

  // Slots needed for `delay_s` at `step_s`: floor(d/h) + 2, so that both
  // interpolation neighbours are still in the ring.
  static std::size_t required_capacity(double delay_s, double step_s) {
    if (!(step_s > 0.0) || !std::isfinite(step_s)) {
      throw std::invalid_argument("delay line: step_s must be > 0, got " + std::to_string(step_s));
    }
    if (!(delay_s >= 0.0) || !std::isfinite(delay_s)) {
      throw std::invalid_argument("delay line: delay_s must be >= 0, got " + std::to_string(delay_s));
    }
    return static_cast<std::size_t>(std::floor(delay_s / step_s + 1e-9)) + 2U;
  }

  DelayLine(std::span<Vector> storage, double delay_s, double step_s) : storage_(storage) {
    const std::size_t needed = required_capacity(delay_s, step_s);
    if (storage.size() < needed) {
      throw std::invalid_argument("delay line: storage has " + std::to_string(storage.size()) +
                                  " slots, needs " + std::to_string(needed));
    }
    const double steps = delay_s / step_s;
    whole_steps_ = static_cast<std::size_t>(std::floor(steps + 1e-9));
    fraction_ = steps - static_cast<double>(whole_steps_);
    if (fraction_ < 1e-9) {
      fraction_ = 0.0;
    }
    capacity_ = whole_steps_ + 2U;
  }

  // Clears the history: the next push fills it with that sample (phi).
  void reset() noexcept { primed_ = false; }

  bool primed() const noexcept { return primed_; }

  // Records x(t_k) and returns x(t_k - d).
  Vector push(const Vector& x) noexcept {
    if (!primed_) {
      for (std::size_t i = 0; i < capacity_; ++i) {
        storage_[i] = x;
      }
      head_ = 0;
      primed_ = true;
    } else {
      head_ = (head_ + 1U == capacity_) ? 0U : head_ + 1U;
      storage_[head_] = x;
    }
    // Without delay the answer is x itself: returning it directly keeps a
    // store-to-load round trip off the caller's critical path.
    if (whole_steps_ == 0U && fraction_ == 0.0) {
      return x;
    }
    return delayed();
  }

  // x(t_k - d) for the newest sample, without recording anything.
  Vector delayed() const noexcept {
    const Vector& near = at(whole_steps_);
    if (fraction_ == 0.0) {
      return near;
    }
    const Vector& far = at(whole_steps_ + 1U);
    return (1.0 - fraction_) * near + fraction_ * far;
  }

  // The sample recorded `age` steps ago (0 = newest); age < whole_steps() + 2.
  // A compare instead of a modulo: this runs twice per simulated step.
  const Vector& at(std::size_t age) const noexcept {
    const std::size_t idx = head_ >= age ? head_ - age : head_ + capacity_ - age;
    return storage_[idx];
  }

  std::size_t whole_steps() const noexcept { return whole_steps_; }
  double fraction() const noexcept { return fraction_; }

 private:
  std::span<Vector> storage_;
  std::size_t capacity_{0};
  std::size_t whole_steps_{0};
  double fraction_{0.0};
  std::size_t head_{0};
  bool primed_{false};
};

}  // namespace tank::control
