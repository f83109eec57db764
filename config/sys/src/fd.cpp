#include "tank/sys/fd.hpp"

#include <unistd.h>

namespace tank::sys {

void Fd::reset(int fd) noexcept {
  if (fd_ >= 0 && fd_ != fd) ::close(fd_);
  fd_ = fd;
}

}  // namespace tank::sys
