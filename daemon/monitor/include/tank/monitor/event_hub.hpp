// The dashboard's event stream (GET /events, Server-Sent Events): a bounded
// ring of encoded events shared by every client, each client a cursor in it.
//
// A new client starts `replay` events back (the dashboard's window), so the
// page draws the last minutes at once. The ring holds `slack` events more than
// that: a client that falls further behind than the slack (it reads slower
// than events arrive) finds its next event evicted and is dropped. Nothing is
// buffered per client beyond its cursor, so memory is the ring's, whatever the
// clients do. At most `max_clients` clients at once.
//
// Thread-safe: the telemetry thread pushes, the HTTP thread reads. A client
// with nothing to read is parked (its connection suspended by the server,
// under the hub's lock) and woken by the next push. A parked client's
// connection is suspended, so it cannot go away until it is woken.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace tank::monitor {

class EventHub {
 public:
  struct Client {
    std::uint64_t next{0};      // index of the next event to send
    std::size_t offset{0};      // bytes of it already sent
    void* connection{nullptr};  // the server's handle, for wake()
    bool parked{false};
    std::size_t preamble_sent{0};  // bytes of the preamble already sent
  };
  enum class Read : std::uint8_t { data, parked, lost, closed };
  using Park = void (*)(void* connection);  // called under the lock: suspend
  using Wake = void (*)(void* connection);  // called after the lock is released: resume

  EventHub(std::size_t replay, std::size_t slack, std::size_t max_clients, Wake wake_fn);

  // Sent to every client before the ring's events (e.g. "retry: 2000" and
  // the page's settings); set before the first client opens.
  void set_preamble(std::string preamble);
  // Appends one event (a whole SSE message, "event: ...\ndata: ...\n\n") and
  // wakes the parked clients.
  void push(std::string message);
  // A new client positioned `replay` events back, or null when max_clients
  // are connected (counted as refused).
  Client* open(void* connection);
  // Copies up to `max` bytes of the client's next events into `buf`, sets `n`.
  // With nothing new: parks it (park(connection) under the lock) unless
  // closed. A client whose next event was evicted: lost (counted as dropped).
  Read read(Client& c, char* buf, std::size_t max, std::size_t& n, Park park);
  // The client's connection is gone (also after lost).
  void close(Client* c);
  // Wakes everyone; from now on read() answers closed.
  void shutdown();

  std::size_t clients() const;
  std::uint64_t refused() const;
  std::uint64_t dropped() const;
  std::uint64_t pushed() const;
  std::size_t capacity() const noexcept { return slots_.size(); }

 private:
  // Marks every parked client awake and returns their connections, to be
  // woken once the lock is released (the server's resume takes locks of its
  // own, and its thread may hold those while it closes a client here).
  std::vector<void*> unpark_all_locked();
  void wake(const std::vector<void*>& connections) const;

  mutable std::mutex mu_;
  std::string preamble_;
  std::vector<std::string> slots_;  // index % size
  std::size_t replay_;
  std::size_t max_clients_;
  Wake wake_;
  std::uint64_t end_{0};  // index of the next event pushed
  std::vector<Client*> clients_;
  std::uint64_t refused_{0};
  std::uint64_t dropped_{0};
  bool closed_{false};
};

}  // namespace tank::monitor
