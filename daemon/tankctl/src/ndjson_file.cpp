#include "ndjson_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>

#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"

namespace tank::tankctl {

NdjsonFile::NdjsonFile(const std::string& file) : fd_(STDOUT_FILENO), shown_(file == "-" ? "stdout" : file) {
  if (file == "-") return;
  owned_ = sys::Fd(::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666));
  if (!owned_) throw Failure(sys::kExitIo, "cannot open " + file + ": " + errno_text(errno));
  fd_ = owned_.get();
}

bool NdjsonFile::write_line(const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EPIPE) return false;
    throw Failure(sys::kExitIo, "write " + shown_ + ": " + errno_text(n < 0 ? errno : EIO));
  }
  return true;
}

void NdjsonFile::close() {
  if (owned_ && ::close(owned_.release()) != 0) throw Failure(sys::kExitIo, "write " + shown_ + ": " + errno_text(errno));
}

}  // namespace tank::tankctl
