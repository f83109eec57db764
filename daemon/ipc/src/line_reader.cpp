#include "tank/ipc/line_reader.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>

namespace tank::ipc {

void LineReader::reset(int fd) {
  fd_ = fd;
  buf_.clear();
  start_ = 0;
  scanned_ = 0;
  discarding_ = false;
  error_ = {};
}

LineReader::Result LineReader::take(std::string_view& line) {
  for (;;) {
    const std::size_t nl = buf_.find('\n', std::max(start_, scanned_));
    if (nl == std::string::npos) {
      scanned_ = buf_.size();
      if (discarding_) {
        // The rest of a line already reported: nothing of it is kept.
        buf_.clear();
        start_ = scanned_ = 0;
        return Result::none;
      }
      if (buf_.size() - start_ > max_line_bytes_) {
        discarding_ = true;
        buf_.clear();
        start_ = scanned_ = 0;
        return Result::too_long;
      }
      return Result::none;
    }
    const std::size_t begin = start_;
    start_ = scanned_ = nl + 1;
    if (discarding_) {
      discarding_ = false;
      continue;
    }
    if (nl - begin > max_line_bytes_) return Result::too_long;
    line = std::string_view(buf_).substr(begin, nl - begin);
    return Result::line;
  }
}

ssize_t LineReader::fill() {
  if (start_ > 0) {
    buf_.erase(0, start_);
    scanned_ -= std::min(scanned_, start_);
    start_ = 0;
  }
  const std::size_t had = buf_.size();
  buf_.resize(had + kChunkBytes);
  const ssize_t n = ::read(fd_, buf_.data() + had, kChunkBytes);
  const int err = errno;
  buf_.resize(had + static_cast<std::size_t>(std::max<ssize_t>(n, 0)));
  errno = err;
  return n;
}

LineReader::Result LineReader::next(std::string& line, std::optional<Clock::time_point> deadline,
                                    const std::function<bool()>& interrupted) {
  bool looked = false;
  for (;;) {
    std::string_view whole;
    const Result taken = take(whole);
    if (taken == Result::line) {
      line.assign(whole);
      return Result::line;
    }
    if (taken == Result::too_long) return Result::too_long;
    if (interrupted && interrupted()) return Result::interrupted;
    int timeout_ms = -1;
    if (deadline) {
      const auto left = std::chrono::ceil<std::chrono::milliseconds>(*deadline - Clock::now()).count();
      if (left <= 0 && looked) return Result::timeout;
      timeout_ms = static_cast<int>(std::clamp<std::int64_t>(left, 0, 1'000'000));
    }
    looked = true;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r < 0) {
      if (errno == EINTR) continue;
      error_ = {"poll", errno};
      return Result::error;
    }
    if (r == 0) continue;  // re-checks the deadline
    const ssize_t n = fill();
    if (n == 0) return Result::eof;
    if (n < 0 && errno != EINTR && errno != EAGAIN) {
      error_ = {"read", errno};
      return Result::error;
    }
  }
}

}  // namespace tank::ipc
