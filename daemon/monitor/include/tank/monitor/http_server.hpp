// tank-monitor's HTTP server, on GNU libmicrohttpd (Debian's
// libmicrohttpd-dev): one epoll thread serves every connection, so idle or
// slow connections cost a descriptor and a bounded buffer, never a thread.
//
//   GET /                 the dashboard (embedded HTML, JS, CSS)
//   GET /dygraph.min.js   Debian's libjs-dygraphs, read from its installed path
//   GET /metrics          the Prometheus text exposition
//   GET /events           Server-Sent Events (EventHub)
//   anything else         404; a method other than GET/HEAD 405
//
// Limits: max_connections connections at once, max_connections_per_ip of
// them from one client address (more are closed at accept), request line and
// headers within kRequestMemoryBytes (more: an error answer), idle_timeout_s
// without traffic closes a connection, and a request whose headers are not
// complete header_timeout_s after the connection opened (or after the
// previous response on it) is closed however it trickles them.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>

#include "tank/config/config.hpp"
#include "tank/monitor/event_hub.hpp"
#include "tank/monitor/metrics.hpp"
#include "tank/sys/fd.hpp"

struct MHD_Daemon;

namespace tank::monitor {

inline constexpr std::size_t kRequestMemoryBytes = 16 * 1024;

// The EventHub's Wake for connections of this server (resumes one).
void wake_connection(void* connection);

struct HttpServerOptions {
  config::ListenAddress listen;
  std::uint32_t max_connections{1024};
  std::uint32_t max_connections_per_ip{64};
  double idle_timeout_s{10.0};
  double header_timeout_s{5.0};
  std::string dygraphs_dir{"/usr/share/javascript/dygraphs"};
};

class HttpServer {
 public:
  // Binds and listens at once; throws std::system_error naming the address
  // when it cannot (in use, not this host's address).
  HttpServer(const HttpServerOptions& options, MetricsStore& metrics, EventHub& events);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Starts the server thread; throws std::runtime_error when MHD refuses.
  void start();
  // Ends every event stream, then stops the thread.
  void stop();

  std::uint16_t port() const noexcept { return port_; }  // the bound port (also when 0 was asked)
  const std::string& url() const noexcept { return url_; }
  HttpStats stats() const;

  // libmicrohttpd's callbacks (C linkage trampolines call these).
  int handle(void* connection, const char* url, const char* method);
  // A connection opened (its fd) or closed; a request on it completed.
  void connection_started(void* connection, int fd);
  void connection_closed(void* connection);
  void request_completed(void* connection);

  // Connections closed for not completing their headers in time.
  std::uint64_t header_timeouts() const noexcept { return header_timeouts_.load(std::memory_order_relaxed); }

 private:
  HttpServerOptions opt_;
  MetricsStore& metrics_;
  EventHub& events_;
  sys::Fd listen_fd_;
  std::uint16_t port_{0};
  std::string url_;
  MHD_Daemon* daemon_{nullptr};
  std::string dygraph_js_;
  std::string dygraph_css_;
  std::atomic<std::uint64_t> requests_{0};
  std::atomic<std::uint64_t> rejected_{0};

  // The header deadline: MHD's own timeout is inactivity only. A watcher
  // thread shuts down (shutdown(2), MHD then closes) each connection whose
  // request headers are late. An entry is removed, under the mutex, before
  // MHD closes the fd, so the fd the watcher shuts down is always that
  // connection's.
  struct Pending {
    int fd;
    std::int64_t since_ns;  // connection opened or previous request completed
    bool headers_done;
  };
  void watch_headers();
  std::mutex pending_mu_;
  std::unordered_map<void*, Pending> pending_;
  std::condition_variable watch_cv_;
  bool watch_stop_{false};
  std::thread watcher_;
  std::atomic<std::uint64_t> header_timeouts_{0};
};

}  // namespace tank::monitor
