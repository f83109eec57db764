#include "tank/ipc/unix_socket.hpp"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <system_error>

namespace tank::ipc {

namespace {
[[noreturn]] void fail(const std::string& what) { throw std::system_error(errno, std::generic_category(), what); }

sockaddr_un make_address(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    errno = ENAMETOOLONG;
    fail("socket path '" + path + "' must be 1.." + std::to_string(sizeof(addr.sun_path) - 1) + " bytes");
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}
}  // namespace

void set_nonblocking(int fd) {
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) fail("fcntl(O_NONBLOCK)");
}

Fd listen_unix(const std::string& path, mode_t mode, int backlog) {
  const sockaddr_un addr = make_address(path);
  Fd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!fd) fail("socket(AF_UNIX) for " + path);
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      errno = EEXIST;
      fail(path + " exists and is not a socket");
    }
    // Is a daemon still serving it? Then refuse; otherwise it is stale.
    Fd probe(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (probe && ::connect(probe.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) {
      errno = EADDRINUSE;
      fail(path + " is in use by a running process");
    }
    if (::unlink(path.c_str()) != 0) fail("unlink stale socket " + path);
  }
  // Bound, chmod-ed and listening under a temporary name, then renamed into
  // place: the socket file appears only once it accepts connections with its
  // final mode.  (Bound at `path` itself, a client that saw the file between
  // bind and listen got ECONNREFUSED; found by the TSan suite's slower timing.)
  const std::string tmp = path + ".new";
  const sockaddr_un tmp_addr = make_address(tmp);
  if (::unlink(tmp.c_str()) != 0 && errno != ENOENT) fail("unlink stale " + tmp);
  if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&tmp_addr), sizeof tmp_addr) != 0) fail("bind " + tmp);
  if (::chmod(tmp.c_str(), mode) != 0) fail("chmod " + tmp);
  if (::listen(fd.get(), backlog) != 0) fail("listen " + tmp);
  if (::rename(tmp.c_str(), path.c_str()) != 0) fail("rename " + tmp + " to " + path);
  return fd;
}

ListeningSocket::ListeningSocket(const std::string& path, mode_t mode, int backlog)
    : fd_(listen_unix(path, mode, backlog)), path_(path) {
  struct stat st {};
  if (::lstat(path_.c_str(), &st) != 0) {
    const int err = errno;
    fd_.reset();
    ::unlink(path_.c_str());
    throw std::system_error(err, std::generic_category(), "lstat " + path_);
  }
  dev_ = st.st_dev;
  ino_ = st.st_ino;
}

void ListeningSocket::close() noexcept {
  if (!fd_) return;
  fd_.reset();
  struct stat st {};
  if (::lstat(path_.c_str(), &st) == 0 && S_ISSOCK(st.st_mode) && st.st_dev == dev_ && st.st_ino == ino_) {
    ::unlink(path_.c_str());
  }
}

Fd connect_unix(const std::string& path) {
  const sockaddr_un addr = make_address(path);
  Fd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (!fd) fail("socket(AF_UNIX)");
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) fail("connect " + path);
  return fd;
}

PeerCredentials peer_credentials(int fd) {
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0) fail("getsockopt(SO_PEERCRED)");
  return PeerCredentials{cred.pid, cred.uid, cred.gid};
}

}  // namespace tank::ipc
