// The one reader of '\n'-delimited lines on a stream fd: tankctl's replies and
// telemetry, tank-monitor's telemetry client and the tests all read through it.
// It buffers what read() returns and hands out whole lines without their '\n';
// a line longer than the maximum is reported once (too_long) and skipped
// through its '\n', so one bad line does not end the stream.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace tank::ipc {

class LineReader {
 public:
  using Clock = std::chrono::steady_clock;

  enum class Result {
    line,         // `line` holds the next whole line
    none,         // take(): no whole line is buffered yet
    too_long,     // a line longer than max_line_bytes was skipped (or is being skipped)
    timeout,      // next(): the deadline passed without a whole line
    eof,          // next(): the stream ended (an unfinished last line is dropped)
    interrupted,  // next(): `interrupted` said so
    error,        // next(): poll() or read() failed; see error()
  };

  // The failed call ("poll" or "read") and its errno, after Result::error.
  struct Error {
    const char* call{""};
    int err{0};
  };

  // Reads `fd` (not owned; blocking or not) in chunks of up to kChunkBytes.
  LineReader(int fd, std::size_t max_line_bytes) : fd_(fd), max_line_bytes_(max_line_bytes) {}

  // Starts over on another fd: whatever was buffered is dropped.
  void reset(int fd);

  // The next whole line already buffered: line (valid until the next call),
  // none or too_long. Never reads the fd.
  Result take(std::string_view& line);

  // One read() into the buffer: the bytes read (> 0), 0 at the end of the
  // stream, or -1 with errno (EAGAIN on a non-blocking fd that has nothing).
  ssize_t fill();

  // Blocks until a whole line (copied into `line`), `deadline` (none: no
  // limit), the end of the stream, an error, or `interrupted` returning true
  // (checked before each wait; a signal handler without SA_RESTART makes the
  // wait return EINTR so that it is checked soon). The fd is looked at once
  // even when the deadline has already passed, so a past deadline still
  // collects what is waiting.
  Result next(std::string& line, std::optional<Clock::time_point> deadline,
              const std::function<bool()>& interrupted = {});

  const Error& error() const noexcept { return error_; }
  // Bytes read and not yet handed out (an unfinished line, or whole lines
  // take() has not returned yet).
  std::size_t buffered_bytes() const noexcept { return buf_.size() - start_; }
  std::size_t max_line_bytes() const noexcept { return max_line_bytes_; }

  static constexpr std::size_t kChunkBytes = 64 * 1024;

 private:
  int fd_;
  std::size_t max_line_bytes_;
  std::string buf_;
  std::size_t start_{0};    // where the unconsumed bytes begin
  std::size_t scanned_{0};  // bytes before this hold no '\n'
  bool discarding_{false};  // inside a line that is too long
  Error error_;
};

}  // namespace tank::ipc
