// An owned file descriptor, closed on destruction: the one fd wrapper of the
// project (CAN sockets, Unix sockets, epoll, signalfd, timerfd).
#pragma once

#include <utility>

namespace tank::sys {

class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) noexcept : fd_(fd) {}
  ~Fd() { reset(); }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  Fd(Fd&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  Fd& operator=(Fd&& o) noexcept {
    if (this != &o) {
      reset();
      fd_ = std::exchange(o.fd_, -1);
    }
    return *this;
  }

  int get() const noexcept { return fd_; }
  explicit operator bool() const noexcept { return fd_ >= 0; }
  int release() noexcept { return std::exchange(fd_, -1); }
  // Closes the descriptor (if any); never throws.
  void reset(int fd = -1) noexcept;

 private:
  int fd_{-1};
};

}  // namespace tank::sys
