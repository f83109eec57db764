// Where `record` and `experiment run` write telemetry lines: a file (or
// stdout for "-"), each line with one write(2) of the whole line and no stdio
// buffer, so that a recording killed at any moment, SIGKILL included, leaves
// whole lines only.
#pragma once

#include <string>

#include "tank/sys/fd.hpp"

namespace tank::tankctl {

class NdjsonFile {
 public:
  // Truncates or creates `file` ("-": stdout); a Failure (exit 74) when it cannot.
  explicit NdjsonFile(const std::string& file);
  // `text` (with its '\n') in whole; a short write is completed. False on
  // EPIPE (the reader closed: SIGPIPE must be ignored); any other error is a
  // Failure (exit 74).
  bool write_line(const std::string& text);
  // Closes the file and reports a deferred write error (NFS, quota) as a Failure.
  void close();
  bool is_stdout() const noexcept { return !owned_; }
  const std::string& shown() const noexcept { return shown_; }

 private:
  sys::Fd owned_;
  int fd_;
  std::string shown_;
};

}  // namespace tank::tankctl
