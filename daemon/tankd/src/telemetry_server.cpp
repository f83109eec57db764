#include "tank/daemon/telemetry_server.hpp"

#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include "tank/sys/clock.hpp"

namespace tank::daemon {

namespace {

constexpr std::uint32_t kReadEvents = EPOLLIN | EPOLLRDHUP;

bool would_block(int err) noexcept { return err == EAGAIN || err == EWOULDBLOCK; }

}  // namespace

struct TelemetryServer::Client {
  sys::Fd fd;
  // The output buffer, [begin, end) pending. Allocated (buffer_bytes) the
  // first time the kernel does not take a whole line at once; never grows.
  std::unique_ptr<char[]> buf;
  std::size_t begin{0};
  std::size_t end{0};
  std::uint32_t interest{0};   // events registered with epoll now
  bool reading{true};          // false after the client shut down its side
  bool dead{false};            // to be removed by reap()
  std::int64_t stalled_since_ns{0};  // first line of the current run of losses
  TelemetryClientInfo info{};

  std::size_t pending() const noexcept { return end - begin; }
};

TelemetryServer::TelemetryServer(int epoll_fd, const std::string& path, mode_t mode, std::uint32_t max_clients,
                                 std::size_t client_buffer_bytes, Clock clock)
    : epoll_fd_(epoll_fd),
      path_(path),
      max_clients_(max_clients),
      buffer_bytes_(client_buffer_bytes),
      clock_(clock ? std::move(clock) : Clock(&sys::monotonic_ns)) {
  if (max_clients_ < 1) throw std::invalid_argument("telemetry: max_clients must be >= 1");
  if (buffer_bytes_ < 1) throw std::invalid_argument("telemetry: client_buffer_bytes must be >= 1");
  // On a throw below, listen_'s destructor removes the socket file again.
  listen_ = ipc::ListeningSocket(path_, mode);
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.fd = listen_.get();
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, listen_.get(), &ev) != 0) {
    throw std::system_error(errno, std::generic_category(), "epoll_ctl(ADD) telemetry socket " + path_);
  }
}

TelemetryServer::~TelemetryServer() {
  for (auto& c : clients_) ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, c->fd.get(), nullptr);
  clients_.clear();
  if (listen_) ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, listen_.get(), nullptr);
  listen_.close();  // removes the socket file, if it is still ours
}

bool TelemetryServer::owns(int fd) const noexcept {
  if (fd == listen_.get()) return true;
  return std::any_of(clients_.begin(), clients_.end(), [fd](const auto& c) { return c->fd.get() == fd; });
}

bool TelemetryServer::handle_event(int fd, std::uint32_t epoll_events) {
  if (fd == listen_.get()) {
    on_listen_readable();
    return true;
  }
  if (find(fd) == nullptr) return false;
  on_client_event(fd, epoll_events);
  return true;
}

TelemetryServer::Client* TelemetryServer::find(int fd) noexcept {
  for (auto& c : clients_) {
    if (c->fd.get() == fd && !c->dead) return c.get();
  }
  return nullptr;
}

void TelemetryServer::on_listen_readable() {
  for (;;) {
    const int fd = ::accept4(listen_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EINTR || errno == ECONNABORTED) continue;
      if (would_block(errno)) return;
      ++stats_.accept_errors;
      if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
        // The connection stays queued and the level-triggered listening
        // socket would wake the loop again at once: stop listening until
        // the next publish() (or a client leaving) retries.
        set_listening(false);
      }
      return;
    }
    accept_one(fd);
  }
}

void TelemetryServer::set_peer_limits(TelemetryPeerLimits limits) {
  if (limits.per_uid_max < 1) throw std::invalid_argument("telemetry: per_uid_max must be >= 1");
  limits_ = std::move(limits);
}

std::string TelemetryServer::refusal(std::optional<uid_t> uid, bool reserved) const {
  const std::string max = "max " + std::to_string(max_clients_);
  if (clients_.size() >= max_clients_) return max;
  if (reserved) return {};
  std::size_t others = 0;
  std::size_t same = 0;
  for (const auto& c : clients_) {
    if (c->dead || c->info.reserved) continue;
    ++others;
    if (uid && c->info.uid == *uid) ++same;
  }
  if (same >= limits_.per_uid_max) return "max " + std::to_string(limits_.per_uid_max) + " per user";
  const std::size_t shared = max_clients_ > limits_.reserved_clients ? max_clients_ - limits_.reserved_clients : 0;
  if (others >= shared) {
    return max + ", " + std::to_string(limits_.reserved_clients) + " kept for " +
           (limits_.reserved_names.empty() ? std::string("reserved users") : limits_.reserved_names);
  }
  return {};
}

void TelemetryServer::accept_one(int raw_fd) {
  sys::Fd fd(raw_fd);
  std::optional<uid_t> uid;
  if (limits_.peer_uid) {
    uid = limits_.peer_uid(fd.get());
  } else {
    try {
      uid = ipc::peer_credentials(fd.get()).uid;
    } catch (const std::system_error&) {
      // Not known: limited like any other user.
    }
  }
  const bool reserved =
      uid && std::find(limits_.reserved_uids.begin(), limits_.reserved_uids.end(), *uid) != limits_.reserved_uids.end();
  if (const std::string why = refusal(uid, reserved); !why.empty()) {
    // Tell the client why before closing (a fresh socket takes this at once).
    const std::string msg = "{\"error\":\"too many telemetry clients (" + why + ")\"}\n";
    (void)::send(fd.get(), msg.data(), msg.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    ++stats_.clients_refused;
    if (clients_.size() < max_clients_) ++stats_.clients_refused_per_user;
    return;
  }
  auto c = std::make_unique<Client>();
  c->info.fd = fd.get();
  c->info.uid = uid.value_or(static_cast<uid_t>(-1));
  c->info.reserved = reserved;
  epoll_event ev{};
  ev.events = kReadEvents;
  ev.data.fd = fd.get();
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd.get(), &ev) != 0) {
    ++stats_.accept_errors;
    return;
  }
  c->interest = kReadEvents;
  c->fd = std::move(fd);
  clients_.push_back(std::move(c));
  ++stats_.clients_accepted;
}

void TelemetryServer::on_client_event(int fd, std::uint32_t epoll_events) {
  Client* c = find(fd);
  if (c == nullptr) return;
  if ((epoll_events & EPOLLERR) != 0U) {
    c->dead = true;
    ++stats_.clients_closed;
  } else {
    if ((epoll_events & kReadEvents) != 0U && c->reading) read_input(*c);
    if (!c->dead && (epoll_events & EPOLLHUP) != 0U) {
      // Both directions are gone: nothing pending can be delivered any more.
      c->dead = true;
      ++stats_.clients_closed;
    }
    if (!c->dead && (epoll_events & EPOLLOUT) != 0U) flush(*c);
  }
  reap();
}

void TelemetryServer::read_input(Client& c) {
  char scratch[4096];
  std::size_t total = 0;
  while (total < kMaxInputPerEvent) {
    const ssize_t n = ::recv(c.fd.get(), scratch, sizeof scratch, MSG_DONTWAIT);
    if (n > 0) {
      total += static_cast<std::size_t>(n);
      continue;
    }
    if (n == 0) {
      // The client shut down its sending side; it may still read (e.g.
      // `socat - UNIX-CONNECT:...` with stdin at EOF): keep streaming, stop
      // watching for input, and wait for a hang-up or a send error.
      c.reading = false;
      update_interest(c);
      break;
    }
    if (errno == EINTR) continue;
    if (!would_block(errno)) {
      c.dead = true;
      ++stats_.clients_closed;
    }
    break;
  }
  c.info.input_bytes_discarded += total;
  stats_.input_bytes_discarded += total;
}

void TelemetryServer::flush(Client& c) {
  while (c.pending() > 0) {
    const ssize_t n = ::send(c.fd.get(), c.buf.get() + c.begin, c.pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.begin += static_cast<std::size_t>(n);
      stats_.bytes_sent += static_cast<std::uint64_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && would_block(errno)) break;
    c.dead = true;  // EPIPE, ECONNRESET, ...
    ++stats_.clients_closed;
    return;
  }
  if (c.pending() == 0) c.begin = c.end = 0;
  update_interest(c);
}

void TelemetryServer::update_interest(Client& c) {
  if (c.dead) return;
  const std::uint32_t want = (c.reading ? kReadEvents : 0U) | (c.pending() > 0 ? std::uint32_t{EPOLLOUT} : 0U);
  if (want == c.interest) return;
  epoll_event ev{};
  ev.events = want;
  ev.data.fd = c.fd.get();
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, c.fd.get(), &ev) != 0) {
    c.dead = true;
    ++stats_.clients_closed;
    return;
  }
  c.interest = want;
}

void TelemetryServer::set_listening(bool on) {
  if (on == listening_ || !listen_) return;
  epoll_event ev{};
  ev.events = on ? std::uint32_t{EPOLLIN} : 0U;
  ev.data.fd = listen_.get();
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, listen_.get(), &ev) == 0) listening_ = on;
}

void TelemetryServer::publish(std::string_view lines) {
  // Where each line ends (one past its '\n'); a last line without one counts too.
  line_ends_.clear();
  for (std::size_t pos = 0; pos < lines.size();) {
    const void* nl = std::memchr(lines.data() + pos, '\n', lines.size() - pos);
    pos = nl == nullptr ? lines.size() : static_cast<std::size_t>(static_cast<const char*>(nl) - lines.data()) + 1;
    line_ends_.push_back(pos);
  }
  stats_.lines_published += line_ends_.size();
  if (!listening_) set_listening(true);
  for (auto& cp : clients_) {
    Client& c = *cp;
    if (!c.dead) publish_to(c, lines);
  }
  reap();
}

void TelemetryServer::publish_to(Client& c, std::string_view lines) {
  std::size_t line = 0;  // the first line not yet handled for this client
  if (c.pending() == 0) {
    // The usual case: the leading lines (those that could fit the buffer at
    // all) go straight to the socket in one send; only what the socket
    // refuses is buffered. A line longer than the buffer is lost for every
    // client, as below.
    std::size_t n = 0;
    while (line < line_ends_.size() && line_ends_[line] - (line == 0 ? 0 : line_ends_[line - 1]) <= buffer_bytes_) {
      n = line_ends_[line++];
    }
    std::size_t sent = 0;
    while (sent < n) {
      const ssize_t k = ::send(c.fd.get(), lines.data() + sent, n - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (k > 0) {
        sent += static_cast<std::size_t>(k);
        stats_.bytes_sent += static_cast<std::uint64_t>(k);
        continue;
      }
      if (k < 0 && errno == EINTR) continue;
      if (k < 0 && would_block(errno)) break;
      c.dead = true;
      ++stats_.clients_closed;
      return;
    }
    if (line > 0) {
      c.info.lost_in_a_row = 0;
      c.info.lines_sent += line;
    }
    if (sent < n) {
      // The socket took part of the leading lines: the rest of them goes
      // into the (empty) buffer, where they fit as long as the untaken part
      // does; the lines that do not are taken back and handled one by one.
      std::size_t keep = line;
      while (keep > 0 && n - sent > buffer_bytes_) {
        const std::size_t start = keep == 1 ? 0 : line_ends_[keep - 2];
        if (start < sent) break;  // partly sent: it has to be completed
        n = start;
        --keep;
      }
      c.info.lines_sent -= line - keep;
      line = keep;
      if (!c.buf) c.buf = std::make_unique<char[]>(buffer_bytes_);
      std::memcpy(c.buf.get(), lines.data() + sent, n - sent);
      c.begin = 0;
      c.end = n - sent;
      c.info.max_pending_bytes = std::max(c.info.max_pending_bytes, c.pending());
      stats_.max_client_pending_bytes = std::max(stats_.max_client_pending_bytes, c.pending());
      update_interest(c);
      if (c.dead) return;
    }
  }
  // Behind (or a line too long for the buffer): line by line, each one whole
  // into the buffer or lost.
  bool appended = false;
  bool flushed = false;
  for (; line < line_ends_.size(); ++line) {
    const std::size_t start = line == 0 ? 0 : line_ends_[line - 1];
    const std::size_t n = line_ends_[line] - start;
    if (c.pending() + n > buffer_bytes_ && c.pending() > 0 && (appended || !flushed)) {
      // Let the socket take what it can before deciding this line is lost.
      // Not only on EPOLLOUT: an AF_UNIX stream socket polls writable only
      // once its queue is down to a quarter, but takes data long before, so
      // a client reading slower than the stream would otherwise see runs of
      // hundreds of lost lines (and be dropped) instead of losing its excess.
      flush(c);
      appended = false;
      flushed = true;
      if (c.dead) return;
    }
    if (c.pending() + n > buffer_bytes_) {
      // No room for the whole line: this client loses it (a seq gap).
      ++c.info.lines_lost;
      ++stats_.lines_lost;
      const std::int64_t now = clock_();
      if (c.info.lost_in_a_row++ == 0) c.stalled_since_ns = now;
      if (c.info.lost_in_a_row >= kMaxLostInARow || now - c.stalled_since_ns > kStallTimeoutNs) {
        c.dead = true;
        ++stats_.clients_dropped;
        return;
      }
      continue;
    }
    c.info.lost_in_a_row = 0;
    ++c.info.lines_sent;
    if (!c.buf) c.buf = std::make_unique<char[]>(buffer_bytes_);
    if (c.end + n > buffer_bytes_) {
      std::memmove(c.buf.get(), c.buf.get() + c.begin, c.pending());
      c.end -= c.begin;
      c.begin = 0;
    }
    std::memcpy(c.buf.get() + c.end, lines.data() + start, n);
    c.end += n;
    c.info.max_pending_bytes = std::max(c.info.max_pending_bytes, c.pending());
    stats_.max_client_pending_bytes = std::max(stats_.max_client_pending_bytes, c.pending());
    appended = true;
  }
  if (appended) flush(c);
}

void TelemetryServer::reap() {
  auto dead = std::remove_if(clients_.begin(), clients_.end(), [this](const std::unique_ptr<Client>& c) {
    if (!c->dead) return false;
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, c->fd.get(), nullptr);
    return true;
  });
  if (dead == clients_.end()) return;
  clients_.erase(dead, clients_.end());  // closes the fds
  if (!listening_) set_listening(true);  // an fd is free again
}

TelemetryServerStats TelemetryServer::stats() const noexcept {
  TelemetryServerStats s = stats_;
  s.clients = clients_.size();
  return s;
}

std::vector<TelemetryClientInfo> TelemetryServer::clients() const {
  std::vector<TelemetryClientInfo> out;
  out.reserve(clients_.size());
  for (const auto& c : clients_) {
    TelemetryClientInfo i = c->info;
    i.pending_bytes = c->pending();
    out.push_back(i);
  }
  return out;
}

}  // namespace tank::daemon
