#include "tank/monitor/http_server.hpp"

#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <spdlog/spdlog.h>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "tank/monitor/dashboard_assets.hpp"
#include "tank/sys/clock.hpp"

namespace tank::monitor {

namespace {

// GET /events is answered from the hub in blocks of this size.
constexpr std::size_t kEventBlockBytes = 4096;
// Each connection's kernel send buffer: fixed, so that a client that stops
// reading holds at most this much in the kernel (loopback autotuning would
// grow it to megabytes), after which nothing can be sent and the idle
// timeout closes the connection.
constexpr int kSendBufferBytes = 32 * 1024;

void on_connection(void* cls, MHD_Connection* connection, void** /*socket_context*/,
                   MHD_ConnectionNotificationCode code) {
  auto* server = static_cast<HttpServer*>(cls);
  if (code == MHD_CONNECTION_NOTIFY_CLOSED) {
    server->connection_closed(connection);
    return;
  }
  if (code != MHD_CONNECTION_NOTIFY_STARTED) return;
  const MHD_ConnectionInfo* info = MHD_get_connection_info(connection, MHD_CONNECTION_INFO_CONNECTION_FD);
  if (info == nullptr) return;
  ::setsockopt(info->connect_fd, SOL_SOCKET, SO_SNDBUF, &kSendBufferBytes, sizeof kSendBufferBytes);
  server->connection_started(connection, info->connect_fd);
}

void on_completed(void* cls, MHD_Connection* connection, void** /*req_cls*/, MHD_RequestTerminationCode /*code*/) {
  static_cast<HttpServer*>(cls)->request_completed(connection);
}

// The page may load only its own files and talk only to its own origin; it
// cannot be framed by another site.
constexpr const char* kContentSecurityPolicy =
    "default-src 'none'; script-src 'self'; style-src 'self' 'unsafe-inline'; connect-src 'self'; img-src 'self' "
    "data:; "
    "frame-ancestors 'none'; base-uri 'none'; form-action 'none'";

std::string read_file_or_empty(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct SseContext {
  EventHub* hub;
  EventHub::Client* client;
};

void park(void* connection) { MHD_suspend_connection(static_cast<MHD_Connection*>(connection)); }

ssize_t sse_reader(void* cls, uint64_t /*pos*/, char* buf, size_t max) {
  auto* ctx = static_cast<SseContext*>(cls);
  std::size_t n = 0;
  switch (ctx->hub->read(*ctx->client, buf, max, n, &park)) {
    case EventHub::Read::data: return static_cast<ssize_t>(n);
    case EventHub::Read::parked: return 0;  // suspended until the next push
    case EventHub::Read::lost: return MHD_CONTENT_READER_END_WITH_ERROR;
    case EventHub::Read::closed: return MHD_CONTENT_READER_END_OF_STREAM;
  }
  return MHD_CONTENT_READER_END_WITH_ERROR;
}

void sse_free(void* cls) {
  auto* ctx = static_cast<SseContext*>(cls);
  ctx->hub->close(ctx->client);
  delete ctx;
}

// libmicrohttpd's own messages (connection limit reached, a request it
// could not parse): warnings, at most one per 5 s, since a flood of bad
// clients must not flood the journal.
void mhd_log(void* /*cls*/, const char* fmt, va_list ap) {
  static std::int64_t next_ns = 0;
  static unsigned suppressed = 0;
  const std::int64_t now = sys::monotonic_ns();
  if (now < next_ns) {
    ++suppressed;
    return;
  }
  char line[512];
  std::vsnprintf(line, sizeof line, fmt, ap);
  std::size_t len = std::strlen(line);
  while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r')) line[--len] = '\0';
  if (suppressed > 0) {
    spdlog::warn("http: {} ({} more messages in the last 5 s not shown)", line, suppressed);
  } else {
    spdlog::warn("http: {}", line);
  }
  suppressed = 0;
  next_ns = now + 5'000'000'000;
}

MHD_Result access_handler(void* cls, MHD_Connection* connection, const char* url, const char* method,
                          const char* /*version*/, const char* /*upload_data*/, size_t* /*upload_data_size*/,
                          void** /*req_cls*/) {
  // Answered on the first call, with the headers: no request here has a
  // body, and one that comes with a body is answered without reading it (MHD
  // then closes the connection).
  return static_cast<HttpServer*>(cls)->handle(connection, url, method) != 0 ? MHD_YES : MHD_NO;
}

int queue(MHD_Connection* c, unsigned status, MHD_Response* r) {
  const MHD_Result ok = MHD_queue_response(c, status, r);
  MHD_destroy_response(r);
  return ok == MHD_YES ? 1 : 0;
}

MHD_Response* text_response(const std::string& body, const char* type) {
  MHD_Response* r = MHD_create_response_from_buffer(body.size(), const_cast<char*>(body.data()), MHD_RESPMEM_MUST_COPY);
  MHD_add_response_header(r, "Content-Type", type);
  MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
  return r;
}

MHD_Response* static_response(std::string_view body, const char* type) {
  MHD_Response* r =
      MHD_create_response_from_buffer(body.size(), const_cast<char*>(body.data()), MHD_RESPMEM_PERSISTENT);
  MHD_add_response_header(r, "Content-Type", type);
  MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
  MHD_add_response_header(r, "Cache-Control", "no-cache");
  return r;
}

std::string address_text(const config::ListenAddress& a, std::uint16_t port) {
  return (a.ipv6 ? "[" + a.host + "]" : a.host) + ":" + std::to_string(port);
}

}  // namespace

void wake_connection(void* connection) { MHD_resume_connection(static_cast<MHD_Connection*>(connection)); }

HttpServer::HttpServer(const HttpServerOptions& options, MetricsStore& metrics, EventHub& events)
    : opt_(options), metrics_(metrics), events_(events) {
  const config::ListenAddress& a = opt_.listen;
  sockaddr_storage ss{};
  socklen_t len = 0;
  if (a.ipv6) {
    auto* s6 = reinterpret_cast<sockaddr_in6*>(&ss);
    s6->sin6_family = AF_INET6;
    s6->sin6_port = htons(a.port);
    if (::inet_pton(AF_INET6, a.host.c_str(), &s6->sin6_addr) != 1) {
      throw std::system_error(EINVAL, std::generic_category(), "listen address " + address_text(a, a.port));
    }
    len = sizeof *s6;
  } else {
    auto* s4 = reinterpret_cast<sockaddr_in*>(&ss);
    s4->sin_family = AF_INET;
    s4->sin_port = htons(a.port);
    if (::inet_pton(AF_INET, a.host.c_str(), &s4->sin_addr) != 1) {
      throw std::system_error(EINVAL, std::generic_category(), "listen address " + address_text(a, a.port));
    }
    len = sizeof *s4;
  }
  listen_fd_.reset(::socket(ss.ss_family, SOCK_STREAM | SOCK_CLOEXEC, 0));
  const std::string what = "cannot listen on " + address_text(a, a.port);
  if (!listen_fd_) throw std::system_error(errno, std::generic_category(), what + ": socket");
  const int one = 1;
  ::setsockopt(listen_fd_.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (a.ipv6) ::setsockopt(listen_fd_.get(), IPPROTO_IPV6, IPV6_V6ONLY, &one, sizeof one);
  if (::bind(listen_fd_.get(), reinterpret_cast<sockaddr*>(&ss), len) != 0) {
    throw std::system_error(errno, std::generic_category(), what);
  }
  if (::listen(listen_fd_.get(), 128) != 0) throw std::system_error(errno, std::generic_category(), what);
  sockaddr_storage bound{};
  socklen_t blen = sizeof bound;
  ::getsockname(listen_fd_.get(), reinterpret_cast<sockaddr*>(&bound), &blen);
  port_ = ntohs(a.ipv6 ? reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port
                       : reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
  url_ = "http://" + address_text(a, port_) + "/";
  dygraph_js_ = read_file_or_empty(opt_.dygraphs_dir + "/dygraph.min.js");
  dygraph_css_ = read_file_or_empty(opt_.dygraphs_dir + "/dygraph.min.css");
  if (dygraph_js_.empty()) {
    spdlog::warn("http: no {}/dygraph.min.js (Debian package libjs-dygraphs): the dashboard shows no plots",
                 opt_.dygraphs_dir);
  }
}

HttpServer::~HttpServer() { stop(); }

void HttpServer::start() {
  const unsigned timeout_s = static_cast<unsigned>(opt_.idle_timeout_s + 0.5);
  // The logger first: MHD reports the options that follow through it.
  // STRICT_FOR_CLIENT 1: a request that breaks HTTP/1.1 (no Host, spaces in
  // the URL or in header names) is refused; browsers and Prometheus never send one.
  daemon_ =
      MHD_start_daemon(MHD_USE_EPOLL_INTERNAL_THREAD | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ERROR_LOG, 0, nullptr,
                       nullptr, &access_handler, this, MHD_OPTION_EXTERNAL_LOGGER, &mhd_log, nullptr,
                       MHD_OPTION_LISTEN_SOCKET, static_cast<MHD_socket>(listen_fd_.get()), MHD_OPTION_CONNECTION_LIMIT,
                       static_cast<unsigned>(opt_.max_connections), MHD_OPTION_CONNECTION_TIMEOUT, timeout_s,
                       MHD_OPTION_CONNECTION_MEMORY_LIMIT, kRequestMemoryBytes, MHD_OPTION_PER_IP_CONNECTION_LIMIT,
                       static_cast<unsigned>(opt_.max_connections_per_ip), MHD_OPTION_NOTIFY_CONNECTION,
                       &on_connection, this, MHD_OPTION_NOTIFY_COMPLETED, &on_completed, this,
                       MHD_OPTION_STRICT_FOR_CLIENT, 1, MHD_OPTION_END);
  if (daemon_ == nullptr) throw std::runtime_error("libmicrohttpd refused to start on " + url_);
  // MHD owns the socket now (it closes it in MHD_stop_daemon).
  (void)listen_fd_.release();
  watch_stop_ = false;
  watcher_ = std::thread([this] { watch_headers(); });
}

void HttpServer::connection_started(void* connection, int fd) {
  const std::lock_guard lock(pending_mu_);
  pending_[connection] = Pending{fd, sys::monotonic_ns(), false};
}

void HttpServer::connection_closed(void* connection) {
  const std::lock_guard lock(pending_mu_);
  pending_.erase(connection);
}

void HttpServer::request_completed(void* connection) {
  // The next request on a kept-alive connection has its own deadline.
  const std::lock_guard lock(pending_mu_);
  const auto it = pending_.find(connection);
  if (it == pending_.end()) return;
  it->second.since_ns = sys::monotonic_ns();
  it->second.headers_done = false;
}

void HttpServer::watch_headers() {
  const auto limit_ns = static_cast<std::int64_t>(opt_.header_timeout_s * 1e9);
  // A quarter of the deadline between looks, at most 250 ms: a connection
  // is closed at most that late.
  const auto step = std::chrono::milliseconds(std::clamp<std::int64_t>(limit_ns / 4'000'000, 10, 250));
  std::unique_lock lock(pending_mu_);
  while (!watch_stop_) {
    watch_cv_.wait_for(lock, step);
    const std::int64_t now = sys::monotonic_ns();
    for (auto& [connection, p] : pending_) {
      if (p.headers_done || now - p.since_ns <= limit_ns) continue;
      ::shutdown(p.fd, SHUT_RDWR);
      p.headers_done = true;  // once; MHD closes it and removes the entry
      header_timeouts_.fetch_add(1, std::memory_order_relaxed);
    }
  }
}

void HttpServer::stop() {
  if (daemon_ == nullptr) return;
  {
    const std::lock_guard lock(pending_mu_);
    watch_stop_ = true;
  }
  watch_cv_.notify_all();
  if (watcher_.joinable()) watcher_.join();
  // Every stream ends (its connections are resumed and finish); suspended
  // connections must not be left when the daemon stops.
  events_.shutdown();
  const std::int64_t deadline = sys::monotonic_ns() + 2'000'000'000;
  while (events_.clients() > 0 && sys::monotonic_ns() < deadline) {
    timespec ts{0, 10'000'000};
    ::nanosleep(&ts, nullptr);
  }
  MHD_stop_daemon(daemon_);
  daemon_ = nullptr;
}

HttpStats HttpServer::stats() const {
  HttpStats s;
  s.sse_clients = events_.clients();
  s.sse_clients_refused = events_.refused();
  s.sse_clients_dropped = events_.dropped();
  s.requests = requests_.load(std::memory_order_relaxed);
  s.requests_rejected = rejected_.load(std::memory_order_relaxed);
  return s;
}

int HttpServer::handle(void* connection_ptr, const char* url, const char* method) {
  auto* c = static_cast<MHD_Connection*>(connection_ptr);
  requests_.fetch_add(1, std::memory_order_relaxed);
  {
    // The headers are in: the deadline no longer applies to this request.
    const std::lock_guard lock(pending_mu_);
    const auto it = pending_.find(connection_ptr);
    if (it != pending_.end()) it->second.headers_done = true;
  }
  const std::string_view path(url);
  auto error = [&](unsigned status, const std::string& message) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    MHD_Response* r = text_response(message + "\n", "text/plain; charset=utf-8");
    if (status == MHD_HTTP_METHOD_NOT_ALLOWED) MHD_add_response_header(r, "Allow", "GET, HEAD");
    if (status == MHD_HTTP_SERVICE_UNAVAILABLE) MHD_add_response_header(r, "Retry-After", "5");
    return queue(c, status, r);
  };
  const bool get = std::strcmp(method, MHD_HTTP_METHOD_GET) == 0;
  const bool head = std::strcmp(method, MHD_HTTP_METHOD_HEAD) == 0;
  if (!get && !head) {
    return error(MHD_HTTP_METHOD_NOT_ALLOWED,
                 std::string("method ") + method + " not allowed: tank-monitor is read-only (GET, HEAD)");
  }
  if (path == "/metrics") {
    MHD_Response* r =
        text_response(metrics_.render(sys::monotonic_ns(), stats()), "text/plain; version=0.0.4; charset=utf-8");
    MHD_add_response_header(r, "Cache-Control", "no-store");
    return queue(c, MHD_HTTP_OK, r);
  }
  if (path == "/events") {
    if (head) {
      MHD_Response* r = text_response("", "text/event-stream");
      return queue(c, MHD_HTTP_OK, r);
    }
    EventHub::Client* client = events_.open(c);
    if (client == nullptr) {
      return error(MHD_HTTP_SERVICE_UNAVAILABLE, "too many event clients (monitor.max_clients)");
    }
    auto* ctx = new SseContext{&events_, client};
    MHD_Response* r =
        MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, kEventBlockBytes, &sse_reader, ctx, &sse_free);
    if (r == nullptr) {
      sse_free(ctx);
      return error(MHD_HTTP_INTERNAL_SERVER_ERROR, "cannot create the event stream");
    }
    MHD_add_response_header(r, "Content-Type", "text/event-stream; charset=utf-8");
    MHD_add_response_header(r, "Cache-Control", "no-store");
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    return queue(c, MHD_HTTP_OK, r);
  }
  if (path == "/" || path == "/index.html") {
    MHD_Response* r = static_response(dashboard_html(), "text/html; charset=utf-8");
    MHD_add_response_header(r, "Content-Security-Policy", kContentSecurityPolicy);
    MHD_add_response_header(r, "X-Frame-Options", "DENY");
    MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
    return queue(c, MHD_HTTP_OK, r);
  }
  if (path == "/favicon.ico") {  // none: say so without an error in the browser's console
    return queue(c, MHD_HTTP_NO_CONTENT, static_response("", "image/x-icon"));
  }
  if (path == "/dashboard.js") return queue(c, MHD_HTTP_OK, static_response(dashboard_js(), "text/javascript"));
  if (path == "/dashboard.css") return queue(c, MHD_HTTP_OK, static_response(dashboard_css(), "text/css"));
  if (path == "/dygraph.min.js" && !dygraph_js_.empty()) {
    return queue(c, MHD_HTTP_OK, static_response(dygraph_js_, "text/javascript"));
  }
  if (path == "/dygraph.min.css" && !dygraph_css_.empty()) {
    return queue(c, MHD_HTTP_OK, static_response(dygraph_css_, "text/css"));
  }
  return error(MHD_HTTP_NOT_FOUND, "not found (try /, /metrics, /events)");
}

}  // namespace tank::monitor
