// AF_UNIX stream sockets, shared by tankd's telemetry and command servers and
// by tankctl. Errors throw std::system_error naming the path and the call
// that failed.
#pragma once

#include <sys/types.h>

#include <string>
#include <utility>

#include "tank/sys/fd.hpp"

namespace tank::ipc {

using sys::Fd;

// Creates a non-blocking, close-on-exec listening socket at `path` with
// permission bits `mode` (set explicitly with chmod: independent of the
// umask). A stale socket file left by a dead daemon is replaced; a live one
// (something accepts connections there) is an error. The parent directory
// must exist.  The file appears at `path` only when it already accepts
// connections (it is set up as `path`.new, then renamed).
Fd listen_unix(const std::string& path, mode_t mode, int backlog = 64);

// A listening socket that owns its file: listen_unix() at construction, and
// at destruction the file is unlinked only if it is still this socket (a
// successor daemon may already have replaced it).
class ListeningSocket {
 public:
  ListeningSocket() = default;
  ListeningSocket(const std::string& path, mode_t mode, int backlog = 64);
  ~ListeningSocket() { close(); }
  ListeningSocket(const ListeningSocket&) = delete;
  ListeningSocket& operator=(const ListeningSocket&) = delete;
  ListeningSocket(ListeningSocket&& o) noexcept
      : fd_(std::move(o.fd_)), path_(std::move(o.path_)), dev_(o.dev_), ino_(o.ino_) {}
  ListeningSocket& operator=(ListeningSocket&& o) noexcept {
    if (this != &o) {
      close();
      fd_ = std::move(o.fd_);
      path_ = std::move(o.path_);
      dev_ = o.dev_;
      ino_ = o.ino_;
    }
    return *this;
  }

  int get() const noexcept { return fd_.get(); }
  explicit operator bool() const noexcept { return static_cast<bool>(fd_); }
  const std::string& path() const noexcept { return path_; }
  // Closes the socket and removes its file (if still ours). Never throws.
  void close() noexcept;

 private:
  Fd fd_;
  std::string path_;
  dev_t dev_{0};
  ino_t ino_{0};
};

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

}  // namespace tank::ipc
