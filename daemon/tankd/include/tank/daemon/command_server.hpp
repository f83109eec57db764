// tankd's control socket: an AF_UNIX stream server driven by the I/O
// thread's epoll loop. Non-blocking throughout; it never blocks the loop.
//
// - Authorization at accept (SO_PEERCRED): a peer is allowed when its uid is
//   in allowed_uids, or its gid is in allowed_gids, or one of the groups its
//   user belongs to (getpwuid_r + getgrouplist) is in allowed_gids. A refused
//   peer gets one error line, then end-of-file. So that its request still
//   goes through (no EPIPE) and it reads the refusal, its connection lingers,
//   discarding input, until it closes. At most kMaxLingering such
//   connections are kept (the oldest is closed first); they do not count
//   against kMaxClients. The same goes for a peer refused because
//   kMaxClients are connected.
// - Per-user limits: one uid holds at most kMaxClientsPerUid connections,
//   and kReservedClients of the kMaxClients slots are kept for the reserved
//   uids (root and tankd's own user), which no per-user cap applies to. A
//   peer over a limit is refused like one over kMaxClients (lingering).
// - Idle timeout: a client that has neither sent a complete line nor taken
//   any of its responses for kIdleTimeoutNs (connected and silent, or
//   trickling a line that never ends) gets an error line and is closed by
//   expire(). A request awaiting the RT loop's outcome is not idle.
// - Framing (CommandStream, command_stream.hpp): one request per
//   '\n'-terminated line; partial reads and several requests in one read are
//   fine; empty (or blank) lines are ignored; a line longer than
//   kMaxLineBytes gets an error and the connection is closed. A final line
//   without '\n' before the peer shuts down writing is handled too.
// - Each line goes to `handler`; a result's RtCommand goes to `forward`, and
//   when `forward` returns false (RT ring full) the client gets a "busy"
//   error instead of the handler's response.
// - A request that awaits the RT loop's outcome (acknowledge) is answered by
//   complete_oldest(), which the daemon calls with each such outcome from the
//   event ring: the rings keep order, so the outcomes come in the order the
//   requests were forwarded. Until then the client's further requests wait
//   unread. One not answered within kOutcomeTimeoutNs (the loop stalled, its
//   event lost) gets an error from expire() and its outcome, should it still
//   come, is dropped.
// - Responses are queued per client. When a client lets more than
//   kMaxPendingOutputBytes pile up, the server stops reading its requests
//   until it drains (backpressure), so the buffer stays bounded.
//
// Registration: every fd is added to `epoll_fd` with epoll_event.data.fd set
// to the fd. The loop calls on_listen_readable() for listen_fd() and
// on_client_event(fd, events) for fds where owns(fd) is true (stale events for
// a fd already closed are ignored). Single-threaded: all calls from the I/O thread.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/command_stream.hpp"
#include "tank/daemon/rate_limit.hpp"
#include "tank/daemon/rt_types.hpp"
#include "tank/ipc/unix_socket.hpp"

namespace tank::daemon {

using ipc::PeerCredentials;

// control.allowed_uids as uid_t.
std::vector<uid_t> resolve_allowed_uids(const config::CommandConfig& c);
// control.allowed_gids; absent = the daemon's own group (getegid()).
std::vector<gid_t> resolve_allowed_gids(const config::CommandConfig& c);

// The authorization rule (see above), exposed for tests.
bool peer_authorized(const PeerCredentials& peer, const std::vector<uid_t>& uids, const std::vector<gid_t>& gids);

class CommandServer {
 public:
  using Handler = std::function<CommandResult(std::string_view line)>;
  // Returns false when the RT ring is full (nothing was queued).
  using Forward = std::function<bool(const RtCommand&)>;
  // Optional: one human-readable line per noteworthy event (refused peer,
  // over-long line, client cap reached, idle client closed, accept failure),
  // for the daemon's log. Those about a peer are rate-limited per uid
  // (SourceLogLimiter), with a summary of what was not said.
  using Notice = std::function<void(const std::string&)>;

  static constexpr std::size_t kMaxLineBytes = CommandStream::kMaxLineBytes;
  static constexpr std::size_t kMaxClients = 32;
  static constexpr std::size_t kMaxPendingOutputBytes = CommandStream::kMaxPendingOutputBytes;
  static constexpr std::size_t kMaxClientsPerUid = 8;
  static constexpr std::size_t kReservedClients = 8;
  static constexpr std::size_t kMaxLingering = 8;
  static constexpr std::int64_t kIdleTimeoutNs = 10'000'000'000;
  static constexpr std::int64_t kOutcomeTimeoutNs = 2'000'000'000;

  using Stats = CommandStats;

  // Creates the listening socket at `path` (see listen_unix; permission bits
  // `mode`, e.g. 0660) and registers it on `epoll_fd`. `handler` and
  // `forward` must be non-empty. Throws std::system_error / std::invalid_argument.
  CommandServer(int epoll_fd, const std::string& path, mode_t mode, std::vector<uid_t> allowed_uids,
                std::vector<gid_t> allowed_gids, Handler handler, Forward forward, Notice notice = {});
  // Deregisters and closes every fd; unlinks the socket file if it is still ours.
  ~CommandServer();
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  int listen_fd() const noexcept { return listen_.get(); }
  bool owns(int fd) const noexcept { return clients_.contains(fd); }
  const std::string& path() const noexcept { return path_; }
  // Admitted clients (not counting refused connections that linger).
  std::size_t client_count() const noexcept { return clients_.size() - lingering_.size(); }
  std::size_t lingering_count() const noexcept { return lingering_.size(); }
  const Stats& stats() const noexcept { return stats_; }
  // The credentials of the client whose request the handler is handling now;
  // nullptr outside a handler call. For the daemon's command log.
  const PeerCredentials* current_peer() const noexcept { return current_peer_; }

  // The uids the reserved slots are kept for (default: root and geteuid()).
  void set_reserved_uids(std::vector<uid_t> uids) { reserved_uids_ = std::move(uids); }
  // The peer's credentials; injectable for tests (default: SO_PEERCRED).
  using PeerLookup = std::function<PeerCredentials(int fd)>;
  void set_peer_lookup(PeerLookup lookup) { peer_lookup_ = std::move(lookup); }

  // Accepts pending connections (a bounded number per call; level-triggered
  // epoll calls again for the rest).
  void on_listen_readable();
  // EPOLLIN / EPOLLOUT / EPOLLHUP / EPOLLERR on a client fd.
  void on_client_event(int fd, std::uint32_t events);

  // The RT loop's outcome of the oldest forwarded request that awaits one:
  // its client gets `response` (dropped when the client is gone or expire()
  // has answered it already).
  void complete_oldest(const std::string& response, bool ok);
  // Answers with an error each awaiting request forwarded more than
  // kOutcomeTimeoutNs before `now_ns` (CLOCK_MONOTONIC), and closes the
  // clients idle for more than kIdleTimeoutNs. Called on the I/O tick.
  void expire(std::int64_t now_ns);
  // Requests forwarded whose outcome has not come yet (answered or not).
  std::size_t awaiting_count() const noexcept { return awaiting_.size(); }

 private:
  struct Client {
    sys::Fd fd;
    PeerCredentials peer{};
    CommandStream stream;      // framing, handling, queued responses
    std::uint32_t interest{0}; // current epoll mask
    bool paused{false};        // reading paused for backpressure
    bool lingering{false};     // refused: input is discarded until the peer closes
    std::size_t discarded{0};  // lingering: bytes thrown away
    std::uint64_t id{0};       // unique per connection (an fd number is reused)
    bool reserved{false};      // a reserved uid: no per-user cap
    std::int64_t progress_ns{0};  // connected, last complete line, or last response bytes taken
  };
  // A forwarded request whose outcome the RT loop has yet to report.
  struct Awaiting {
    int fd;
    std::uint64_t id;
    std::int64_t since_ns;
    bool answered;  // expire() has answered it
  };

  void admit(sys::Fd conn);
  // Why a new authorized peer may not connect now; empty when it may.
  std::string over_limit(const PeerCredentials& peer, bool reserved) const;
  void expire_idle(std::int64_t now_ns);
  void reject(sys::Fd conn, std::string_view message);
  void linger(sys::Fd conn, const PeerCredentials& peer, std::string_view message);
  void discard_input(Client& c);
  bool accept_with_reserve();
  bool read_input(Client& c);
  bool process_lines(Client& c);
  bool flush(Client& c);
  void service(Client& c);
  bool update_interest(Client& c);
  void close_client(Client& c);
  void notice(const std::string& message) const;
  // A notice about a peer: rate-limited per uid like the command log.
  void notice_from(uid_t uid, std::int64_t now_ns, const std::string& message);
  void notice_suppressed(const SourceLogLimiter::Suppressed& s) const;

  int epoll_fd_;
  std::string path_;
  std::vector<uid_t> uids_;
  std::vector<gid_t> gids_;
  Handler handler_;
  Forward forward_;
  Notice notice_;
  std::vector<uid_t> reserved_uids_;
  PeerLookup peer_lookup_;
  SourceLogLimiter notice_limit_{kCommandLogBurst, kCommandLogWindowNs, kCommandLogSources};
  ipc::ListeningSocket listen_;
  sys::Fd reserve_;  // spare fd, given up to shed a connection when out of fds (EMFILE)
  std::unordered_map<int, Client> clients_;  // admitted and lingering
  std::deque<int> lingering_;                // lingering fds, oldest first
  std::deque<Awaiting> awaiting_;            // in the order they were forwarded
  std::uint64_t next_id_{1};
  Stats stats_{};
  const PeerCredentials* current_peer_{nullptr};
};

}  // namespace tank::daemon
