// tankd's telemetry socket: an AF_UNIX stream socket that streams every
// published line (NDJSON, see telemetry_json.hpp) to every connected client.
//
// Runs on the I/O thread inside an epoll loop that it does not own: it adds
// its listening socket (EPOLLIN) and each client (EPOLLIN | EPOLLRDHUP, plus
// EPOLLOUT only while that client has output pending) to `epoll_fd`, always
// with epoll_event.data.fd set to the fd, so the loop dispatches with
//   if (server.owns(ev.data.fd)) server.handle_event(ev.data.fd, ev.events);
// (or calls on_listen_readable / on_client_event itself).
//
// Nothing here ever blocks or waits for a client: sockets are non-blocking
// and each client has its own bounded output buffer. A slow client loses
// lines (it sees a gap in `seq`) and, when it keeps its buffer full, is
// disconnected; the other clients are not affected. What clients send is
// read and thrown away. Not thread-safe: one thread calls everything.
//
// Per-user limits (set_peer_limits, SO_PEERCRED at accept): one uid holds at
// most per_uid_max connections, and `reserved_clients` of max_clients are
// kept for the reserved uids (root, the monitor's user), which no per-user
// cap applies to: a local user cannot take every slot and blind supervision.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tank/ipc/unix_socket.hpp"

namespace tank::daemon {

struct TelemetryServerStats {
  std::size_t clients{0};                 // connected now
  std::uint64_t clients_accepted{0};      // connections accepted and served
  std::uint64_t clients_refused{0};       // over a limit: accepted and closed at once
  std::uint64_t clients_refused_per_user{0};  // of those: over the per-user cap or the reserve
  std::uint64_t clients_dropped{0};       // disconnected for not reading (buffer kept full)
  std::uint64_t clients_closed{0};        // went away themselves (hang-up, error)
  std::uint64_t lines_published{0};       // publish() calls
  std::uint64_t bytes_sent{0};            // to all clients
  std::uint64_t lines_lost{0};            // sum over clients of lines that did not fit
  std::uint64_t input_bytes_discarded{0}; // what clients sent us
  std::uint64_t accept_errors{0};         // accept() failures (EMFILE, ...): listening pauses until the next publish
  std::size_t max_client_pending_bytes{0};// high-water mark of any client's buffer (<= client_buffer_bytes)
};

// One connected client, for monitoring and tests.
struct TelemetryClientInfo {
  int fd{-1};
  uid_t uid{static_cast<uid_t>(-1)};  // SO_PEERCRED (-1: not known)
  bool reserved{false};               // a reserved uid (see TelemetryPeerLimits)
  std::size_t pending_bytes{0};      // buffered, not yet accepted by the kernel
  std::size_t max_pending_bytes{0};  // high-water mark
  std::uint64_t lines_sent{0};       // lines accepted into its stream (sent or buffered)
  std::uint64_t lines_lost{0};
  std::uint64_t lost_in_a_row{0};    // current run of lines that did not fit
  std::uint64_t input_bytes_discarded{0};
};

// Who may hold how many connections. The defaults limit nobody (one cap:
// max_clients); tankd sets them from telemetry.max_clients_per_uid,
// telemetry.reserved_clients and the reserved users (docs/protocols.md).
struct TelemetryPeerLimits {
  std::uint32_t per_uid_max{UINT32_MAX};  // connections one non-reserved uid holds at once
  std::uint32_t reserved_clients{0};      // of max_clients, only reserved uids may take these
  std::vector<uid_t> reserved_uids;       // no per-uid cap; may use every slot
  std::string reserved_names;             // for the refusal message ("root and tank-monitor")
  // The peer's uid; injectable for tests (default: SO_PEERCRED). nullopt:
  // not known, counted as one more non-reserved user.
  std::function<std::optional<uid_t>(int fd)> peer_uid;
};

class TelemetryServer {
 public:
  // Monotonic nanoseconds; injectable for tests of the stall timeout.
  using Clock = std::function<std::int64_t()>;

  // A client whose buffer had no room for a line is disconnected when it has
  // had no room for longer than this, or for this many lines in a row.
  static constexpr std::int64_t kStallTimeoutNs = 2'000'000'000;
  static constexpr std::uint64_t kMaxLostInARow = 100;
  // Per readable event at most this much client input is read (and
  // discarded), so a client that floods us cannot hold up the loop.
  static constexpr std::size_t kMaxInputPerEvent = 64 * 1024;

  // Listens at `path` (see listen_unix: stale sockets are replaced, the mode
  // is set explicitly) and registers the listening socket with `epoll_fd`.
  // max_clients >= 1; client_buffer_bytes >= 1 and should hold many lines (a
  // line longer than it is lost for every client). Throws std::system_error,
  // or std::invalid_argument for bad limits.
  TelemetryServer(int epoll_fd, const std::string& path, mode_t mode, std::uint32_t max_clients,
                  std::size_t client_buffer_bytes, Clock clock = {});
  // Unregisters and closes every fd and unlinks the socket path (if it is
  // still the socket this server created).
  ~TelemetryServer();

  TelemetryServer(const TelemetryServer&) = delete;
  TelemetryServer& operator=(const TelemetryServer&) = delete;
  TelemetryServer(TelemetryServer&&) = delete;
  TelemetryServer& operator=(TelemetryServer&&) = delete;

  int listen_fd() const noexcept { return listen_.get(); }
  const std::string& path() const noexcept { return path_; }

  // True when `fd` is the listening socket or one of the clients.
  bool owns(int fd) const noexcept;
  // Dispatches an epoll event for an fd this server owns; false (and nothing
  // done) for any other fd.
  bool handle_event(int fd, std::uint32_t epoll_events);

  // The listening socket is readable: accepts every pending connection.
  void on_listen_readable();
  // An event for a client fd (unknown fds are ignored: the client may have
  // been removed earlier in the same epoll_wait batch).
  void on_client_event(int fd, std::uint32_t epoll_events);

  // Queues `lines` (one or more whole NDJSON lines, each ending in '\n') for
  // every client and writes as much as each socket takes now, in one send
  // per client when it is not behind. Lines are kept or lost whole, and
  // counted, one by one. Never blocks.
  void publish(std::string_view lines);

  // Replaces the per-user limits (for the connections accepted from now on).
  void set_peer_limits(TelemetryPeerLimits limits);

  TelemetryServerStats stats() const noexcept;
  std::vector<TelemetryClientInfo> clients() const;

 private:
  struct Client;

  Client* find(int fd) noexcept;
  // The refusal for a new client of `uid`, or empty when it may connect.
  std::string refusal(std::optional<uid_t> uid, bool reserved) const;
  void accept_one(int fd);
  void flush(Client& c);
  void publish_to(Client& c, std::string_view lines);
  void read_input(Client& c);
  void update_interest(Client& c);
  void reap();
  void set_listening(bool on);

  int epoll_fd_;
  std::string path_;
  std::uint32_t max_clients_;
  std::size_t buffer_bytes_;
  Clock clock_;
  ipc::ListeningSocket listen_;
  bool listening_{true};  // EPOLLIN registered for listen_ (off while out of fds)
  std::vector<std::unique_ptr<Client>> clients_;
  TelemetryPeerLimits limits_{};
  std::vector<std::size_t> line_ends_;  // of the lines being published
  TelemetryServerStats stats_{};
};

}  // namespace tank::daemon
