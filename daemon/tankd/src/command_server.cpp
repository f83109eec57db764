#include "tank/daemon/command_server.hpp"

#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <optional>
#include <cerrno>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "tank/sys/clock.hpp"

namespace tank::daemon {

namespace {

constexpr int kAcceptsPerEvent = 64;
constexpr std::size_t kReadChunk = 16 * 1024;
constexpr std::size_t kDrainLimit = 64 * 1024;

bool contains(const auto& list, auto value) { return std::find(list.begin(), list.end(), value) != list.end(); }

// Discards what the peer sent and we will not read, so that closing does not
// turn its next read into ECONNRESET before it has seen our last line.
void drain(int fd) {
  char buf[4096];
  std::size_t total = 0;
  while (total < kDrainLimit) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      total += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    break;
  }
}

// The groups `uid`'s user belongs to (primary and supplementary, from the
// user and group databases); empty when the user cannot be looked up.
std::vector<gid_t> user_groups(uid_t uid) {
  long size_hint = ::sysconf(_SC_GETPW_R_SIZE_MAX);
  std::vector<char> buf(size_hint > 0 ? static_cast<std::size_t>(size_hint) : 16384);
  passwd pw{};
  passwd* found = nullptr;
  for (;;) {
    const int rc = ::getpwuid_r(uid, &pw, buf.data(), buf.size(), &found);
    if (rc == ERANGE && buf.size() < (1U << 20)) {
      buf.resize(buf.size() * 2);
      continue;
    }
    if (rc != 0 || found == nullptr) return {};
    break;
  }
  std::vector<gid_t> groups(32);
  for (int attempt = 0; attempt < 8; ++attempt) {
    int n = static_cast<int>(groups.size());
    if (::getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) >= 0) {
      groups.resize(static_cast<std::size_t>(std::max(n, 0)));
      return groups;
    }
    // Too small: n is the number needed (glibc); grow at least twofold.
    groups.resize(std::max(static_cast<std::size_t>(std::max(n, 0)), groups.size() * 2));
  }
  return {};
}

}  // namespace

std::vector<uid_t> resolve_allowed_uids(const config::CommandConfig& c) {
  return std::vector<uid_t>(c.allowed_uids.begin(), c.allowed_uids.end());
}

std::vector<gid_t> resolve_allowed_gids(const config::CommandConfig& c) {
  if (!c.allowed_gids) return {::getegid()};
  return std::vector<gid_t>(c.allowed_gids->begin(), c.allowed_gids->end());
}

bool peer_authorized(const PeerCredentials& peer, const std::vector<uid_t>& uids, const std::vector<gid_t>& gids) {
  if (contains(uids, peer.uid)) return true;
  if (contains(gids, peer.gid)) return true;
  if (gids.empty()) return false;
  for (gid_t g : user_groups(peer.uid)) {
    if (contains(gids, g)) return true;
  }
  return false;
}

CommandServer::CommandServer(int epoll_fd, const std::string& path, mode_t mode, std::vector<uid_t> allowed_uids,
                             std::vector<gid_t> allowed_gids, Handler handler, Forward forward, Notice notice)
    : epoll_fd_(epoll_fd),
      path_(path),
      uids_(std::move(allowed_uids)),
      gids_(std::move(allowed_gids)),
      handler_(std::move(handler)),
      forward_(std::move(forward)),
      notice_(std::move(notice)),
      reserved_uids_{0, ::geteuid()} {
  if (!handler_ || !forward_) throw std::invalid_argument("CommandServer: handler and forward are required");
  // On a throw below, listen_'s destructor removes the socket file again.
  listen_ = ipc::ListeningSocket(path_, mode);
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = listen_.get();
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, listen_.get(), &ev) != 0) {
    throw std::system_error(errno, std::generic_category(), "epoll_ctl(ADD) for " + path_);
  }
  reserve_ = sys::Fd(::open("/dev/null", O_RDONLY | O_CLOEXEC));
}

CommandServer::~CommandServer() {
  for (auto& [fd, c] : clients_) ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  clients_.clear();
  if (listen_) ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, listen_.get(), nullptr);
  listen_.close();  // removes the socket file, if it is still ours
}

void CommandServer::notice(const std::string& message) const {
  if (!notice_) return;
  try {
    notice_(message);
  } catch (...) {
    // Logging must not take the server down.
  }
}

void CommandServer::notice_from(uid_t uid, std::int64_t now_ns, const std::string& message) {
  std::optional<SourceLogLimiter::Suppressed> ended;
  const bool say = notice_limit_.admit(uid, now_ns, ended);
  if (ended) notice_suppressed(*ended);
  if (say) notice(message);
}

void CommandServer::notice_suppressed(const SourceLogLimiter::Suppressed& s) const {
  const std::string who =
      s.key == SourceLogLimiter::kOtherSources ? std::string("other peers") : "uid " + std::to_string(s.key);
  notice("command socket: " + std::to_string(s.count) + " notices about " + who + " not logged in the last " +
         std::to_string(s.window_ns / 1'000'000'000) + " s (more than " + std::to_string(notice_limit_.burst()) +
         " per " + std::to_string(notice_limit_.window_ns() / 1'000'000'000) + " s)");
}

void CommandServer::on_listen_readable() {
  for (int i = 0; i < kAcceptsPerEvent; ++i) {
    const int fd = ::accept4(listen_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd >= 0) {
      admit(sys::Fd(fd));
      continue;
    }
    const int err = errno;
    if (err == EAGAIN || err == EWOULDBLOCK) return;
    if (err == EINTR || err == ECONNABORTED || err == EPROTO) continue;
    ++stats_.accept_errors;
    if ((err == EMFILE || err == ENFILE) && accept_with_reserve()) continue;
    notice("command socket: accept failed: " + std::system_category().message(err));
    return;
  }
}

// Out of fds: the pending connection would make level-triggered epoll report
// the listening socket forever. Give up the spare fd, accept, refuse, re-arm.
bool CommandServer::accept_with_reserve() {
  if (!reserve_) return false;
  reserve_.reset();
  sys::Fd conn(::accept4(listen_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
  const bool accepted = static_cast<bool>(conn);
  if (accepted) {
    ++stats_.rejected_full;
    reject(std::move(conn), "tankd is out of file descriptors, retry later");
  }
  reserve_ = sys::Fd(::open("/dev/null", O_RDONLY | O_CLOEXEC));
  notice("command socket: out of file descriptors, a connection was refused");
  return accepted;
}

// Refuses and closes at once (no fd to spare for lingering).
void CommandServer::reject(sys::Fd conn, std::string_view message) {
  std::string line = error_response(message);
  line += '\n';
  // A fresh socket's send buffer is empty: one short line fits, no blocking.
  [[maybe_unused]] const ssize_t n = ::send(conn.get(), line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  drain(conn.get());
  ::shutdown(conn.get(), SHUT_RDWR);
}

// Refuses `conn` with one line and end-of-file, but keeps reading (and
// discarding) until the peer closes: closing at once could fail the peer's
// pending send with EPIPE before it reads why.
void CommandServer::linger(sys::Fd conn, const PeerCredentials& peer, std::string_view message) {
  std::string line = error_response(message);
  line += '\n';
  [[maybe_unused]] const ssize_t n = ::send(conn.get(), line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  ::shutdown(conn.get(), SHUT_WR);
  while (lingering_.size() >= kMaxLingering) {
    auto oldest = clients_.find(lingering_.front());
    if (oldest == clients_.end()) {
      lingering_.pop_front();
      continue;
    }
    close_client(oldest->second);
  }
  const int fd = conn.get();
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = fd;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
    drain(fd);
    return;
  }
  Client c;
  c.fd = std::move(conn);
  c.peer = peer;
  c.interest = EPOLLIN;
  c.lingering = true;
  clients_.emplace(fd, std::move(c));
  lingering_.push_back(fd);
}

void CommandServer::discard_input(Client& c) {
  char buf[4096];
  const ssize_t n = ::recv(c.fd.get(), buf, sizeof buf, 0);
  if (n > 0) {
    c.discarded += static_cast<std::size_t>(n);
    if (c.discarded > kDrainLimit) close_client(c);
    return;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return;
  close_client(c);  // end-of-file or error: the peer is done
}

std::string CommandServer::over_limit(const PeerCredentials& peer, bool reserved) const {
  const std::size_t admitted = client_count();
  if (admitted >= kMaxClients) return "too many clients (" + std::to_string(kMaxClients) + " connected), retry later";
  if (reserved) return {};
  std::size_t others = 0;
  std::size_t same = 0;
  for (const auto& [fd, c] : clients_) {
    if (c.lingering || c.reserved) continue;
    ++others;
    if (c.peer.uid == peer.uid) ++same;
  }
  if (same >= kMaxClientsPerUid) {
    return "too many clients (" + std::to_string(same) + " connected from uid " + std::to_string(peer.uid) + ", max " +
           std::to_string(kMaxClientsPerUid) + " per user), retry later";
  }
  if (others >= kMaxClients - kReservedClients) {
    return "too many clients (" + std::to_string(admitted) + " connected, " + std::to_string(kReservedClients) +
           " kept for root), retry later";
  }
  return {};
}

void CommandServer::admit(sys::Fd conn) {
  PeerCredentials peer{};
  try {
    peer = peer_lookup_ ? peer_lookup_(conn.get()) : ipc::peer_credentials(conn.get());
  } catch (const std::system_error& e) {
    ++stats_.refused;
    notice(std::string("command socket: refused a peer without credentials: ") + e.what());
    return;
  }
  if (!peer_authorized(peer, uids_, gids_)) {
    ++stats_.refused;
    const std::string ids = "uid " + std::to_string(peer.uid) + " gid " + std::to_string(peer.gid);
    linger(std::move(conn), peer, "not authorized: " + ids + " is not in control.allowed_uids/allowed_gids");
    notice_from(peer.uid, sys::monotonic_ns(),
                "command socket: refused pid " + std::to_string(peer.pid) + " " + ids +
                    " (not in control.allowed_uids/allowed_gids)");
    return;
  }
  const bool reserved = contains(reserved_uids_, peer.uid);
  if (const std::string why = over_limit(peer, reserved); !why.empty()) {
    ++stats_.rejected_full;
    linger(std::move(conn), peer, why);
    notice_from(peer.uid, sys::monotonic_ns(),
                "command socket: refused pid " + std::to_string(peer.pid) + " uid " + std::to_string(peer.uid) +
                    ": " + why);
    return;
  }
  const int fd = conn.get();
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = fd;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
    notice("command socket: epoll_ctl(ADD) failed: " + std::system_category().message(errno));
    return;
  }
  Client c;
  c.fd = std::move(conn);
  c.peer = peer;
  c.interest = EPOLLIN;
  c.id = next_id_++;
  c.reserved = reserved;
  c.progress_ns = sys::monotonic_ns();
  clients_.emplace(fd, std::move(c));
  ++stats_.accepted;
}

void CommandServer::on_client_event(int fd, std::uint32_t events) {
  auto it = clients_.find(fd);
  if (it == clients_.end()) return;  // stale: closed earlier in this batch
  Client& c = it->second;
  if (c.lingering) {
    discard_input(c);
    return;
  }
  if ((events & (EPOLLIN | EPOLLHUP | EPOLLERR)) != 0 && (c.interest & EPOLLIN) != 0) {
    if (!read_input(c)) return;
  }
  service(c);
}

// One read per event: level-triggered epoll reports the rest, and the input
// buffer stays bounded (a partial line of at most kMaxLineBytes plus one chunk).
bool CommandServer::read_input(Client& c) {
  char buf[kReadChunk];
  const ssize_t n = ::recv(c.fd.get(), buf, sizeof buf, 0);
  if (n > 0) {
    c.stream.receive(std::string_view(buf, static_cast<std::size_t>(n)));
    return true;
  }
  if (n == 0) {
    c.stream.receive_eof();
    return true;
  }
  if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return true;
  close_client(c);  // ECONNRESET and the like
  return false;
}

void CommandServer::service(Client& c) {
  // Alternate handling and sending while both make progress: a client that
  // reads promptly gets all its buffered requests answered now.
  for (;;) {
    if (!flush(c)) return;
    if (!process_lines(c)) break;
  }
  if (!flush(c)) return;
  if (c.stream.done() && c.stream.pending() == 0) {
    close_client(c);
    return;
  }
  update_interest(c);
}

// Handles complete lines while the output is below its bound; returns whether
// any input was consumed.
bool CommandServer::process_lines(Client& c) {
  const bool was_closing = c.stream.closing();
  const bool was_awaiting = c.stream.awaiting();
  current_peer_ = &c.peer;
  bool progressed = false;
  try {
    progressed = c.stream.process(handler_, forward_, stats_);
  } catch (...) {
    current_peer_ = nullptr;
    throw;
  }
  current_peer_ = nullptr;
  if (progressed) c.progress_ns = sys::monotonic_ns();
  if (!was_awaiting && c.stream.awaiting()) awaiting_.push_back({c.fd.get(), c.id, sys::monotonic_ns(), false});
  if (!was_closing && c.stream.closing()) {
    notice_from(c.peer.uid, sys::monotonic_ns(),
                "command socket: pid " + std::to_string(c.peer.pid) + " sent a request line longer than " +
                    std::to_string(kMaxLineBytes) + " bytes; closed");
  }
  return progressed;
}

bool CommandServer::flush(Client& c) {
  while (c.stream.pending() > 0) {
    const std::string_view out = c.stream.pending_output();
    const ssize_t n = ::send(c.fd.get(), out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.stream.consume_output(static_cast<std::size_t>(n));
      c.progress_ns = sys::monotonic_ns();
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    close_client(c);  // EPIPE, ECONNRESET: the peer is gone
    return false;
  }
  c.stream.compact_output();
  return true;
}

bool CommandServer::update_interest(Client& c) {
  const bool full = c.stream.pending() >= kMaxPendingOutputBytes;
  const bool open = !c.stream.closing() && !c.stream.eof();
  // While a request awaits the loop's outcome nothing more is read: the input
  // buffer stays bounded, and the requests after it wait in the socket.
  const bool reading = open && !full && !c.stream.awaiting();
  if (open && full && !c.paused) ++stats_.read_pauses;
  c.paused = open && full;
  std::uint32_t want = 0;
  if (reading) want |= EPOLLIN;
  if (c.stream.pending() > 0) want |= EPOLLOUT;
  if (want == c.interest) return true;
  epoll_event ev{};
  ev.events = want;
  ev.data.fd = c.fd.get();
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, c.fd.get(), &ev) != 0) {
    close_client(c);
    return false;
  }
  c.interest = want;
  return true;
}

void CommandServer::complete_oldest(const std::string& response, bool ok) {
  if (awaiting_.empty()) return;
  const Awaiting a = awaiting_.front();
  awaiting_.pop_front();
  if (a.answered) return;
  const auto it = clients_.find(a.fd);
  if (it == clients_.end() || it->second.id != a.id || !it->second.stream.awaiting()) return;
  it->second.stream.complete(response, ok, stats_);
  service(it->second);
}

void CommandServer::expire(std::int64_t now_ns) {
  // By index: answering services the client, which may queue another awaiting request.
  for (std::size_t i = 0; i < awaiting_.size(); ++i) {
    Awaiting& a = awaiting_[i];
    if (a.answered || now_ns - a.since_ns <= kOutcomeTimeoutNs) continue;
    a.answered = true;  // stays queued: its outcome may still come, and must not answer the next one
    const auto it = clients_.find(a.fd);
    if (it == clients_.end() || it->second.id != a.id || !it->second.stream.awaiting()) continue;
    it->second.stream.complete(error_response("the RT loop did not report the command's outcome within " +
                                              std::to_string(kOutcomeTimeoutNs / 1'000'000'000) +
                                              " s; `tankctl status` shows the state now"),
                               false, stats_);
    service(it->second);
  }
  // Answered ones at the front whose outcome never came (an event lost) are
  // kept: dropping them would pair the next outcome with the wrong request.
  expire_idle(now_ns);
  notice_limit_.poll(now_ns, [this](const SourceLogLimiter::Suppressed& s) { notice_suppressed(s); });
}

void CommandServer::expire_idle(std::int64_t now_ns) {
  std::vector<int> idle;
  for (const auto& [fd, c] : clients_) {
    if (c.lingering || c.stream.awaiting() || now_ns - c.progress_ns <= kIdleTimeoutNs) continue;
    idle.push_back(fd);
  }
  for (const int fd : idle) {
    auto it = clients_.find(fd);
    if (it == clients_.end()) continue;
    Client& c = it->second;
    ++stats_.idle_closed;
    std::string line = error_response("idle for more than " + std::to_string(kIdleTimeoutNs / 1'000'000'000) +
                                      " s (no complete request line, no response read); closed");
    line += '\n';
    [[maybe_unused]] const ssize_t n = ::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    notice_from(c.peer.uid, now_ns,
                "command socket: closed idle pid " + std::to_string(c.peer.pid) + " uid " + std::to_string(c.peer.uid));
    drain(fd);
    ::shutdown(fd, SHUT_RDWR);
    close_client(c);
  }
}

void CommandServer::close_client(Client& c) {
  const int fd = c.fd.get();
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  if (c.stream.closing()) drain(fd);
  if (c.lingering) std::erase(lingering_, fd);
  clients_.erase(fd);  // closes the fd; `c` is gone
}

}  // namespace tank::daemon
