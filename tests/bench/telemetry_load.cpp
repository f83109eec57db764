// telemetry_load: a load generator for tankd's telemetry socket (make
// bench-telemetry, make bench-rt). It connects three kinds of clients and
// prints one JSON object with what each kind saw:
//   fast    read everything as soon as it arrives (or every --poll-ms), and
//           check `seq` for gaps: the lines they lost;
//   slow    read at most --slow-bytes-per-s each: tankd must drop lines (or
//           them) without holding up anyone else;
//   silent  never read; with --reconnect they connect again whenever tankd
//           drops them, so tankd always holds its worst case of buffers.
// It stops after --duration s, or earlier once every reading client has
// seen end-of-file (tankd stopped). Each client records when it saw EOF, so
// the caller can tell a drop (before tankd stopped) from the stop itself.
// The generator measures its own CPU time and each line's lag (receive time
// minus the line's `wall_s`), so a run shows whether the generator kept up.
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace {

enum class Kind { fast, slow, silent };

double realtime_s() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

double monotonic_s() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

struct Options {
  std::string socket;
  int fast{0};
  int slow{0};
  int silent{0};
  bool reconnect{false};
  double slow_bytes_per_s{100'000.0};
  double duration_s{10.0};
  double poll_ms{0.0};
  int threads{1};
};

struct Client {
  Kind kind{Kind::fast};
  int fd{-1};
  std::string carry;  // a partial line from the previous read
  bool have_seq{false};
  std::uint64_t next_seq{0};
  std::uint64_t lines{0};
  std::uint64_t bytes{0};
  std::uint64_t lost{0};     // missing seq numbers
  std::uint64_t gaps{0};     // runs of missing seq numbers
  std::uint64_t refused{0};  // got tankd's "too many clients" line
  std::uint64_t connects{0};
  double eof_at_s{-1.0};  // since the generator started; -1: never
  double tokens{0.0};     // slow clients: bytes they may read now
};

// Lag samples (ms), at most one per read, kept as a coarse histogram in
// 0.1 ms bins up to 10 s so that a thread never allocates in its loop.
struct LagHistogram {
  static constexpr std::size_t kBins = 100'001;
  std::vector<std::uint64_t> bins = std::vector<std::uint64_t>(kBins, 0);
  double max_ms{0.0};
  std::uint64_t count{0};
  void record(double ms) {
    if (ms < 0) ms = 0;
    const auto b = std::min<std::size_t>(kBins - 1, static_cast<std::size_t>(ms * 10.0));
    ++bins[b];
    ++count;
    max_ms = std::max(max_ms, ms);
  }
  void merge(const LagHistogram& o) {
    for (std::size_t i = 0; i < kBins; ++i) bins[i] += o.bins[i];
    count += o.count;
    max_ms = std::max(max_ms, o.max_ms);
  }
  double quantile(double q) const {
    if (count == 0) return 0.0;
    const auto need = static_cast<std::uint64_t>(q * static_cast<double>(count) + 0.999999);
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBins; ++i) {
      seen += bins[i];
      if (seen >= need) return std::min(static_cast<double>(i + 1) / 10.0, max_ms);
    }
    return max_ms;
  }
};

int connect_to(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  // A non-blocking AF_UNIX connect completes at once or fails (EAGAIN while
  // tankd's listen backlog of 64 is full: retry for up to 10 s).
  for (int attempt = 0; attempt < 10000; ++attempt) {
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) return fd;
    if (errno != EAGAIN) break;
    ::usleep(1000);
  }
  ::close(fd);
  return -1;
}

// The value of the number after `key` in `line`, or NaN.
double number_after(std::string_view line, std::string_view key) {
  const auto pos = line.find(key);
  if (pos == std::string_view::npos) return __builtin_nan("");
  const std::string num(line.substr(pos + key.size(), 32));
  return std::strtod(num.c_str(), nullptr);
}

class Worker {
 public:
  Worker(const Options& o, std::vector<Client> clients, double start_s, std::atomic<bool>& stop)
      : o_(o), clients_(std::move(clients)), start_s_(start_s), stop_(stop), buf_(1 << 16) {}

  void run() {
    ep_ = ::epoll_create1(EPOLL_CLOEXEC);
    for (std::size_t i = 0; i < clients_.size(); ++i) open_client(i);
    std::vector<epoll_event> events(256);
    double last_s = monotonic_s();
    const bool had_readers = readers_left() > 0;
    while (!stop_.load(std::memory_order_relaxed)) {
      const double now_s = monotonic_s();
      if (now_s - start_s_ >= o_.duration_s) break;
      if (had_readers && readers_left() == 0) break;  // tankd stopped
      const int timeout_ms = o_.slow > 0 ? 10 : 100;
      const int n = ::epoll_wait(ep_, events.data(), static_cast<int>(events.size()), timeout_ms);
      for (int k = 0; k < n; ++k) {
        const std::size_t i = events[static_cast<std::size_t>(k)].data.u32;
        Client& c = clients_[i];
        if (c.fd < 0) continue;
        if (c.kind == Kind::silent) {
          // Only hang-ups are watched: tankd dropped this client.
          hang_up(i);
          continue;
        }
        if (c.kind == Kind::fast)
          read_client(i, SIZE_MAX);
        else if ((events[static_cast<std::size_t>(k)].events & (EPOLLHUP | EPOLLRDHUP)) != 0U)
          read_client(i, SIZE_MAX);
      }
      const double after_s = monotonic_s();
      if (o_.slow > 0) {
        const double dt = after_s - last_s;
        for (std::size_t i = 0; i < clients_.size(); ++i) {
          Client& c = clients_[i];
          if (c.kind != Kind::slow || c.fd < 0) continue;
          c.tokens = std::min(c.tokens + dt * o_.slow_bytes_per_s, o_.slow_bytes_per_s);
          if (c.tokens >= 1.0) read_client(i, static_cast<std::size_t>(c.tokens));
        }
      }
      last_s = after_s;
      if (o_.poll_ms > 0) ::usleep(static_cast<useconds_t>(o_.poll_ms * 1000));
    }
    for (auto& c : clients_) {
      if (c.fd >= 0) ::close(c.fd);
    }
    ::close(ep_);
  }

  const std::vector<Client>& clients() const { return clients_; }
  const LagHistogram& lag() const { return lag_; }

 private:
  std::size_t readers_left() const {
    return static_cast<std::size_t>(std::count_if(clients_.begin(), clients_.end(),
                                                  [](const Client& c) { return c.kind != Kind::silent && c.fd >= 0; }));
  }

  void open_client(std::size_t i) {
    Client& c = clients_[i];
    c.fd = connect_to(o_.socket);
    if (c.fd < 0) {
      std::fprintf(stderr, "telemetry_load: cannot connect to %s: %s\n", o_.socket.c_str(), std::strerror(errno));
      std::exit(1);
    }
    ++c.connects;
    c.carry.clear();
    c.have_seq = false;
    epoll_event ev{};
    // Slow clients are read on their own schedule; epoll only tells of hang-ups.
    ev.events = c.kind == Kind::fast ? std::uint32_t{EPOLLIN | EPOLLRDHUP} : std::uint32_t{EPOLLRDHUP};
    ev.data.u32 = static_cast<std::uint32_t>(i);
    ::epoll_ctl(ep_, EPOLL_CTL_ADD, c.fd, &ev);
  }

  void hang_up(std::size_t i) {
    Client& c = clients_[i];
    ::epoll_ctl(ep_, EPOLL_CTL_DEL, c.fd, nullptr);
    ::close(c.fd);
    c.fd = -1;
    if (c.eof_at_s < 0) c.eof_at_s = monotonic_s() - start_s_;
    if (c.kind == Kind::silent && o_.reconnect && !stop_.load(std::memory_order_relaxed)) open_client(i);
  }

  void read_client(std::size_t i, std::size_t budget) {
    Client& c = clients_[i];
    while (budget > 0) {
      const std::size_t want = std::min(budget, buf_.size());
      const ssize_t n = ::recv(c.fd, buf_.data(), want, MSG_DONTWAIT);
      if (n > 0) {
        if (budget != SIZE_MAX) {
          budget -= static_cast<std::size_t>(n);
          c.tokens -= static_cast<double>(n);
        }
        consume(c, std::string_view(buf_.data(), static_cast<std::size_t>(n)));
        continue;
      }
      if (n == 0) {
        hang_up(i);
        return;
      }
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) hang_up(i);
      return;
    }
  }

  void consume(Client& c, std::string_view data) {
    c.bytes += data.size();
    std::string_view last_line;  // the newest complete line, for the lag
    while (!data.empty()) {
      const auto nl = data.find('\n');
      if (nl == std::string_view::npos) {
        c.carry.append(data);
        break;
      }
      if (c.carry.empty()) {
        last_line = data.substr(0, nl);
      } else {
        c.carry.append(data.substr(0, nl));
        lag_line_.swap(c.carry);
        c.carry.clear();
        last_line = lag_line_;
      }
      on_line(c, last_line);
      data.remove_prefix(nl + 1);
    }
    if (c.kind == Kind::fast && !last_line.empty()) {
      const double wall = number_after(last_line.substr(0, 128), "\"wall_s\":");
      if (wall == wall) lag_.record((realtime_s() - wall) * 1e3);
    }
  }

  static void on_line(Client& c, std::string_view line) {
    ++c.lines;
    constexpr std::string_view kSeq = "{\"seq\":";
    if (line.substr(0, kSeq.size()) != kSeq) {
      if (line.find("too many telemetry clients") != std::string_view::npos) ++c.refused;
      return;
    }
    const std::uint64_t seq = std::strtoull(std::string(line.substr(kSeq.size(), 24)).c_str(), nullptr, 10);
    if (c.have_seq && seq > c.next_seq) {
      c.lost += seq - c.next_seq;
      ++c.gaps;
    }
    c.have_seq = true;
    c.next_seq = seq + 1;
  }

  const Options& o_;
  std::vector<Client> clients_;
  double start_s_;
  std::atomic<bool>& stop_;
  std::vector<char> buf_;
  std::string lag_line_;
  LagHistogram lag_;
  int ep_{-1};
};

void usage() {
  std::fprintf(stderr,
               "usage: telemetry_load --socket PATH [--fast N] [--slow N [--slow-bytes-per-s B]]\n"
               "                      [--silent N [--reconnect]] [--duration S] [--poll-ms MS] [--threads T]\n");
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage();
      return argv[++i];
    };
    if (a == "--socket")
      o.socket = value();
    else if (a == "--fast")
      o.fast = std::stoi(value());
    else if (a == "--slow")
      o.slow = std::stoi(value());
    else if (a == "--silent")
      o.silent = std::stoi(value());
    else if (a == "--reconnect")
      o.reconnect = true;
    else if (a == "--slow-bytes-per-s")
      o.slow_bytes_per_s = std::stod(value());
    else if (a == "--duration")
      o.duration_s = std::stod(value());
    else if (a == "--poll-ms")
      o.poll_ms = std::stod(value());
    else if (a == "--threads")
      o.threads = std::max(1, std::stoi(value()));
    else
      usage();
  }
  if (o.socket.empty() || o.fast + o.slow + o.silent <= 0) usage();
  return o;
}

void print_kind(const char* name, Kind kind, const std::vector<Client>& all, double wall_s, bool comma) {
  std::uint64_t n = 0, lines = 0, bytes = 0, lost = 0, gaps = 0, refused = 0, connects = 0, eof = 0;
  std::uint64_t clients_losing = 0;
  double first_eof = -1.0;
  for (const auto& c : all) {
    if (c.kind != kind) continue;
    ++n;
    lines += c.lines;
    bytes += c.bytes;
    lost += c.lost;
    gaps += c.gaps;
    refused += c.refused;
    connects += c.connects;
    if (c.lost > 0) ++clients_losing;
    if (c.eof_at_s >= 0) {
      ++eof;
      if (first_eof < 0 || c.eof_at_s < first_eof) first_eof = c.eof_at_s;
    }
  }
  std::printf(
      "  \"%s\": {\"clients\": %llu, \"connects\": %llu, \"lines\": %llu, \"bytes\": %llu, \"bytes_per_s\": %.0f, "
      "\"lines_lost\": %llu, \"gaps\": %llu, \"clients_losing\": %llu, \"refused\": %llu, \"eof\": %llu, "
      "\"first_eof_s\": %.3f}%s\n",
      name, static_cast<unsigned long long>(n), static_cast<unsigned long long>(connects),
      static_cast<unsigned long long>(lines), static_cast<unsigned long long>(bytes),
      wall_s > 0 ? static_cast<double>(bytes) / wall_s : 0.0, static_cast<unsigned long long>(lost),
      static_cast<unsigned long long>(gaps), static_cast<unsigned long long>(clients_losing),
      static_cast<unsigned long long>(refused), static_cast<unsigned long long>(eof), first_eof, comma ? "," : "");
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  std::vector<std::vector<Client>> per_thread(static_cast<std::size_t>(o.threads));
  int k = 0;
  auto deal = [&](Kind kind, int count) {
    for (int i = 0; i < count; ++i, ++k) {
      Client c;
      c.kind = kind;
      per_thread[static_cast<std::size_t>(k % o.threads)].push_back(std::move(c));
    }
  };
  deal(Kind::fast, o.fast);
  deal(Kind::slow, o.slow);
  deal(Kind::silent, o.silent);

  std::atomic<bool> stop{false};
  const double start_s = monotonic_s();
  std::vector<std::unique_ptr<Worker>> workers;
  for (auto& clients : per_thread) workers.push_back(std::make_unique<Worker>(o, std::move(clients), start_s, stop));
  std::vector<std::thread> threads;
  for (auto& w : workers) threads.emplace_back([&w] { w->run(); });
  for (auto& t : threads) t.join();
  const double wall_s = monotonic_s() - start_s;

  std::vector<Client> all;
  LagHistogram lag;
  for (const auto& w : workers) {
    all.insert(all.end(), w->clients().begin(), w->clients().end());
    lag.merge(w->lag());
  }
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  const double cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                       static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
  std::printf("{\n  \"wall_s\": %.3f, \"cpu_s\": %.3f, \"cpu_fraction_of_one_core\": %.3f, \"threads\": %d,\n", wall_s,
              cpu_s, wall_s > 0 ? cpu_s / wall_s : 0.0, o.threads);
  std::printf("  \"fast_lag_ms\": {\"samples\": %llu, \"p50\": %.1f, \"p99\": %.1f, \"max\": %.1f},\n",
              static_cast<unsigned long long>(lag.count), lag.quantile(0.5), lag.quantile(0.99), lag.max_ms);
  print_kind("fast", Kind::fast, all, wall_s, true);
  print_kind("slow", Kind::slow, all, wall_s, true);
  print_kind("silent", Kind::silent, all, wall_s, false);
  std::printf("}\n");
  return 0;
}
