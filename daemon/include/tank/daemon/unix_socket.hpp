// Small RAII helpers over AF_UNIX stream sockets, shared by the telemetry and
// command servers and by tankctl. Errors throw std::system_error naming the
// path and the call that failed.
#pragma once

#include <sys/types.h>

#include <string>
#include <utility>

namespace tank::daemon {

// Owns a file descriptor; closes it on destruction.
class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) noexcept : fd_(fd) {}
  ~Fd();
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  Fd(Fd&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  Fd& operator=(Fd&& o) noexcept;
  int get() const noexcept { return fd_; }
  explicit operator bool() const noexcept { return fd_ >= 0; }
  int release() noexcept { return std::exchange(fd_, -1); }
  void reset() noexcept;

 private:
  int fd_{-1};
};

// Creates a non-blocking, close-on-exec listening socket at `path` with
// permission bits `mode` (set explicitly with fchmod/chmod: independent of the
// umask). A stale socket file left by a dead daemon is replaced; a live one
// (something accepts connections there) is an error. The parent directory
// must exist.  The file appears at `path` only when it already accepts
// connections (it is set up as `path`.new, then renamed).
Fd listen_unix(const std::string& path, mode_t mode, int backlog = 64);

// Connects (blocking) to the socket at `path`.
Fd connect_unix(const std::string& path);

// Peer credentials of a connected AF_UNIX socket (SO_PEERCRED).
struct PeerCredentials {
  pid_t pid{0};
  uid_t uid{0};
  gid_t gid{0};
};
PeerCredentials peer_credentials(int fd);

void set_nonblocking(int fd);

}  // namespace tank::daemon
