// The telemetry socket server (many clients, slow and hostile ones, limits),
// over real AF_UNIX sockets in a temporary folder. The line it carries is
// tested in tests/ipc/telemetry_line_test.cpp.
#include <gtest/gtest.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "tank/daemon/rt_types.hpp"
#include "tank/ipc/line_reader.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "tank/daemon/telemetry_server.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "temp_dir.hpp"

namespace {

using nlohmann::json;
using tank::ipc::encode_telemetry_line;
using tank::sys::Fd;
using tank::test::TempDir;
using tank::daemon::TelemetrySample;
using tank::daemon::TelemetryServer;
using tank::ipc::TimingSummary;

// A line's worth of sample: what the server carries does not matter here,
// only its size and its seq.
TelemetrySample typical_sample(std::uint64_t cycle) {
  TelemetrySample s;
  s.cycle = cycle;
  s.t_ns = 12'340'000'000 + static_cast<std::int64_t>(cycle) * 10'000'000;
  s.state = tank::control::SafetyState::running;
  s.level_m = 0.3987;
  s.setpoint_m = 0.4;
  s.driver = {cycle, cycle, 1, 2, 3, 4};
  return s;
}

const TimingSummary kTiming{21.5, 80.25, 140.0, 12.0};

// ------------------------------------------------------------------ server

class Epoll {
 public:
  Epoll() : fd_(::epoll_create1(EPOLL_CLOEXEC)) {
    if (!fd_) throw std::system_error(errno, std::generic_category(), "epoll_create1");
  }
  int get() const { return fd_.get(); }

  // One epoll_wait; every event goes to the server. Returns the event count.
  int pump(TelemetryServer& server, int timeout_ms = 0) {
    epoll_event evs[64];
    const int n = ::epoll_wait(fd_.get(), evs, 64, timeout_ms);
    // An fd may be gone already (removed earlier in the batch): ignored.
    for (int i = 0; i < n; ++i) server.handle_event(evs[i].data.fd, evs[i].events);
    return n;
  }

 private:
  Fd fd_;
};

Fd connect_client(const std::string& path) {
  Fd fd = tank::ipc::connect_unix(path);
  tank::ipc::set_nonblocking(fd.get());
  return fd;
}

// Reads everything available now. Returns false at end of stream.
bool drain(int fd, std::string& acc) {
  char buf[65536];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) {
      acc.append(buf, static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0) return false;
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return true;
    return false;  // ECONNRESET
  }
}

// A reading client: checks that the seqs it sees are 0, 1, 2, ... exactly.
struct Reader {
  Fd fd;
  tank::ipc::LineReader in{-1, 1U << 20};
  std::uint64_t next_seq{0};
  std::uint64_t bytes{0};
  std::size_t lines{0};
  std::size_t bad{0};  // out-of-order seqs or unparsable lines
  bool eof{false};

  void connect(const std::string& path) {
    fd = connect_client(path);
    in.reset(fd.get());
  }

  // Reads everything available now, then checks each whole line.
  void poll() {
    if (eof) return;
    for (;;) {
      const ssize_t n = in.fill();
      if (n > 0) {
        bytes += static_cast<std::uint64_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      eof = n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK);  // ECONNRESET
      break;
    }
    std::string_view line;
    for (auto r = in.take(line); r != tank::ipc::LineReader::Result::none; r = in.take(line)) {
      const json j = r == tank::ipc::LineReader::Result::line ? json::parse(line, nullptr, false) : json();
      if (j.is_discarded() || !j.contains("seq") || j["seq"] != next_seq) {
        ++bad;
        if (bad < 5) ADD_FAILURE() << "expected seq " << next_seq << ", got " << line.substr(0, 80);
      }
      next_seq = (j.is_object() && j.contains("seq") ? j["seq"].get<std::uint64_t>() : next_seq) + 1;
      ++lines;
    }
  }
};

TEST(TelemetryServer, TwentyClientsSlowAndHostileOnesDoNotDisturbTheReaders) {
  TempDir dir;
  Epoll ep;
  constexpr std::size_t kCap = 256 * 1024;
  const std::string path = dir.file("telemetry.sock");
  TelemetryServer server(ep.get(), path, 0664, 64, kCap);

  constexpr std::size_t kClients = 20;
  constexpr std::size_t kNonReader = 0;
  constexpr std::size_t kGarbage = 1;
  std::vector<Reader> clients(kClients);
  for (auto& c : clients) c.connect(path);
  for (int i = 0; i < 100 && server.stats().clients < kClients; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, kClients);
  // Connections are accepted in the order they were made, and the server
  // lists its clients in accept order: its fd for our client 0 is the first.
  const int non_reader_server_fd = server.clients().at(0).fd;

  // Clients 2..5 read in bursts: they stop for 300 lines at a time, longer
  // than the kernel's socket buffer holds, so the server's own buffer and the
  // EPOLLOUT path carry them. The others read after every line.
  auto bursty = [](std::size_t idx) { return idx >= 2 && idx <= 5; };

  constexpr std::uint64_t kLines = 5000;
  std::size_t line_bytes_max = 0;
  std::size_t non_reader_max_pending = 0;
  bool non_reader_seen_full = false;
  std::string garbage(512, '\0');
  for (std::size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>(i * 37 + 11);

  for (std::uint64_t seq = 0; seq < kLines; ++seq) {
    const std::string line = encode_telemetry_line(typical_sample(seq), seq, kTiming);
    line_bytes_max = std::max(line_bytes_max, line.size());
    server.publish(line);

    // The hostile client: garbage, all the time (and it reads too).
    (void)::send(clients[kGarbage].fd.get(), garbage.data(), garbage.size(), MSG_DONTWAIT | MSG_NOSIGNAL);

    ep.pump(server);
    for (std::size_t idx = 0; idx < kClients; ++idx) {
      if (idx == kNonReader) continue;
      if (bursty(idx) && (seq / 300) % 2 == 1) continue;
      clients[idx].poll();
    }
    // Memory stays bounded: no client's buffer ever exceeds the cap.
    for (const auto& info : server.clients()) {
      ASSERT_LE(info.pending_bytes, kCap);
      if (info.fd == non_reader_server_fd) {
        non_reader_max_pending = std::max(non_reader_max_pending, info.pending_bytes);
        if (info.lines_lost > 0) non_reader_seen_full = true;
      }
    }
  }
  // Let everyone catch up (bounded number of rounds, not a timing assertion).
  for (int round = 0; round < 2000; ++round) {
    bool done = true;
    for (std::size_t idx = 0; idx < kClients; ++idx) {
      if (idx == kNonReader) continue;
      clients[idx].poll();
      done = done && clients[idx].next_seq == kLines;
    }
    if (done) break;
    ep.pump(server, 1);
  }

  const auto st = server.stats();
  for (std::size_t idx = 0; idx < kClients; ++idx) {
    if (idx == kNonReader) continue;
    EXPECT_EQ(clients[idx].lines, kLines) << "client " << idx;
    EXPECT_EQ(clients[idx].next_seq, kLines) << "client " << idx;
    EXPECT_EQ(clients[idx].bad, 0U) << "client " << idx;
    EXPECT_FALSE(clients[idx].eof) << "client " << idx;
  }
  for (const auto& info : server.clients()) {
    EXPECT_EQ(info.lines_lost, 0U) << "a reading client lost lines (fd " << info.fd << ")";
    EXPECT_EQ(info.lines_sent, kLines);
  }

  // The non-reader filled its buffer, lost lines and was disconnected.
  EXPECT_TRUE(non_reader_seen_full);
  EXPECT_EQ(st.clients_dropped, 1U);
  EXPECT_EQ(st.clients, kClients - 1);
  EXPECT_GE(st.lines_lost, 1U);
  EXPECT_GT(non_reader_max_pending, kCap - line_bytes_max) << "its buffer should have filled up";
  EXPECT_LE(non_reader_max_pending, kCap);
  EXPECT_LE(st.max_client_pending_bytes, kCap);
  // Bursty readers did need the server's buffer.
  EXPECT_GT(st.max_client_pending_bytes, 0U);

  // What the non-reader got before being dropped is whole, increasing lines,
  // then the end of the stream.
  Reader& nr = clients[kNonReader];
  std::string acc;
  for (int i = 0; i < 100 && drain(nr.fd.get(), acc); ++i) {
  }
  ASSERT_FALSE(drain(nr.fd.get(), acc)) << "the dropped client's stream must end";
  ASSERT_FALSE(acc.empty());
  EXPECT_EQ(acc.back(), '\n') << "the stream ends with a whole line";
  std::int64_t last = -1;
  std::size_t nr_lines = 0;
  std::size_t start = 0;
  for (std::size_t nl = acc.find('\n'); nl != std::string::npos; nl = acc.find('\n', start)) {
    const json j = json::parse(acc.substr(start, nl - start));
    const auto s = j.at("seq").get<std::int64_t>();
    EXPECT_GT(s, last);
    last = s;
    ++nr_lines;
    start = nl + 1;
  }
  EXPECT_GT(nr_lines, 0U);
  EXPECT_LT(nr_lines, kLines);

  // The garbage was read and thrown away.
  EXPECT_GT(st.input_bytes_discarded, 0U);
  EXPECT_EQ(st.lines_published, kLines);
  std::uint64_t received = 0;
  for (std::size_t idx = 0; idx < kClients; ++idx) received += idx == kNonReader ? acc.size() : clients[idx].bytes;
  EXPECT_EQ(st.bytes_sent, received) << "every byte sent reached a client";
}

TEST(TelemetryServer, MaxClientsIsEnforced) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  TelemetryServer server(ep.get(), path, 0664, 3, 64 * 1024);

  std::vector<Fd> fds;
  for (int i = 0; i < 5; ++i) fds.push_back(connect_client(path));
  for (int i = 0; i < 100 && server.stats().clients_refused < 2; ++i) ep.pump(server, 10);
  auto st = server.stats();
  EXPECT_EQ(st.clients, 3U);
  EXPECT_EQ(st.clients_accepted, 3U);
  EXPECT_EQ(st.clients_refused, 2U);

  // Connections are accepted in order: the last two were refused, told why,
  // and closed; the first three get telemetry.
  server.publish("{\"seq\":0}\n");
  for (int i = 0; i < 5; ++i) {
    std::string acc;
    bool open = true;
    for (int k = 0; k < 100 && open; ++k) {
      open = drain(fds[static_cast<std::size_t>(i)].get(), acc);
      if (i < 3 && !acc.empty()) break;
      if (open) ::usleep(1000);
    }
    if (i < 3) {
      EXPECT_TRUE(open) << i;
      EXPECT_EQ(acc, "{\"seq\":0}\n") << i;
    } else {
      EXPECT_FALSE(open) << i;
      EXPECT_NE(acc.find("too many telemetry clients"), std::string::npos) << acc;
    }
  }

  // A slot freed is a slot available again.
  fds[0].reset();
  for (int i = 0; i < 100 && server.stats().clients > 2; ++i) ep.pump(server, 10);
  EXPECT_EQ(server.stats().clients, 2U);
  fds.push_back(connect_client(path));
  for (int i = 0; i < 100 && server.stats().clients < 3; ++i) ep.pump(server, 10);
  st = server.stats();
  EXPECT_EQ(st.clients, 3U);
  EXPECT_EQ(st.clients_refused, 2U);
  EXPECT_EQ(st.clients_closed, 1U);
}

// Fixed-size lines, so whether one fits does not depend on its length.
std::string fixed_line(std::uint64_t seq) {
  std::string s = "{\"seq\":" + std::to_string(seq) + ",\"pad\":\"";
  s.append(400 - s.size() - 3, 'x');
  s += "\"}\n";
  return s;
}

TEST(TelemetryServer, NonReaderIsDroppedAfterAHundredLostLinesInARow) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  std::int64_t now = 0;  // the clock never moves: only the count rule can fire
  TelemetryServer server(ep.get(), path, 0664, 8, 8 * 1024, [&now] { return now; });
  Fd client = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 1U);

  std::uint64_t seq = 0;
  for (; seq < 100000 && server.stats().clients == 1; ++seq) {
    server.publish(fixed_line(seq));
    const auto infos = server.clients();
    if (!infos.empty()) {
      ASSERT_LE(infos[0].pending_bytes, 8U * 1024U);
    }
  }
  const auto st = server.stats();
  EXPECT_EQ(st.clients, 0U);
  EXPECT_EQ(st.clients_dropped, 1U);
  EXPECT_EQ(st.lines_lost, TelemetryServer::kMaxLostInARow);
  EXPECT_LE(st.max_client_pending_bytes, 8U * 1024U);
  EXPECT_GT(st.max_client_pending_bytes, 8U * 1024U - 400U);
}

TEST(TelemetryServer, ClientWithoutRoomForTwoSecondsIsDropped) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  std::int64_t now = 1'000'000'000;
  TelemetryServer server(ep.get(), path, 0664, 8, 8 * 1024, [&now] { return now; });
  Fd client = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 1U);

  std::uint64_t seq = 0;
  while (seq < 100000 && server.stats().lines_lost == 0) server.publish(fixed_line(seq++));
  ASSERT_EQ(server.stats().lines_lost, 1U);

  now += 1'900'000'000;  // still within 2 s of the first loss
  server.publish(fixed_line(seq++));
  EXPECT_EQ(server.stats().clients, 1U);
  EXPECT_EQ(server.stats().lines_lost, 2U);

  now += 200'000'000;  // 2.1 s without room
  server.publish(fixed_line(seq++));
  const auto st = server.stats();
  EXPECT_EQ(st.clients, 0U);
  EXPECT_EQ(st.clients_dropped, 1U);
  EXPECT_EQ(st.lines_lost, 3U);
}

TEST(TelemetryServer, ClientThatCatchesUpStartsAFreshCount) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  std::int64_t now = 0;
  TelemetryServer server(ep.get(), path, 0664, 8, 8 * 1024, [&now] { return now; });
  Reader r;
  r.connect(path);
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 1U);

  // Three rounds of 60 lost lines each (never 100 in a row), reading in between.
  std::uint64_t seq = 0;
  std::uint64_t lost_before = 0;
  for (int round = 0; round < 3; ++round) {
    while (server.stats().lines_lost == lost_before) server.publish(fixed_line(seq++));
    for (int k = 1; k < 60; ++k) server.publish(fixed_line(seq++));
    EXPECT_EQ(server.stats().lines_lost, lost_before + 60);
    lost_before = server.stats().lines_lost;
    now += 1'000'000'000;
    // Read everything: the server flushes on EPOLLOUT.
    for (int k = 0; k < 200; ++k) {
      std::string discarded;
      (void)drain(r.fd.get(), discarded);
      ep.pump(server, 1);
      const auto infos = server.clients();
      if (!infos.empty() && infos[0].pending_bytes == 0 && k > 5) break;
    }
    server.publish(fixed_line(seq++));  // fits: ends the run of losses
    ASSERT_EQ(server.stats().clients, 1U);
    EXPECT_EQ(server.clients()[0].lost_in_a_row, 0U);
  }
  EXPECT_EQ(server.stats().clients_dropped, 0U);
}

TEST(TelemetryServer, BatchesAreSentWholeToReadersAndKeptOrLostLineByLineForOthers) {
  // GIVEN an 8 KiB buffer per client, a reader and a non-reader, and
  // batches of 7 lines (2800 bytes) published at once
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  std::int64_t now = 0;  // the clock never moves: only the count rule can drop
  TelemetryServer server(ep.get(), path, 0664, 8, 8 * 1024, [&now] { return now; });
  Reader reader;
  reader.connect(path);
  Fd non_reader = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 2; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 2U);
  const int non_reader_server_fd = server.clients().at(1).fd;

  constexpr int kBatch = 7;
  std::uint64_t seq = 0;
  std::uint64_t batches = 0;
  std::uint64_t non_reader_lost = 0;
  std::uint64_t non_reader_sent = 0;  // lines it was given (sent, or buffered when it was dropped)
  bool saw_partial_batch = false;     // a batch of which the non-reader kept some lines and lost others
  while (batches < 2000 && server.stats().clients_dropped == 0) {
    std::string lines;
    for (int k = 0; k < kBatch; ++k) lines += fixed_line(seq++);
    server.publish(lines);
    ++batches;
    for (const auto& info : server.clients()) {
      ASSERT_LE(info.pending_bytes, 8U * 1024U);
      if (info.fd != non_reader_server_fd) continue;
      const std::uint64_t lost_now = info.lines_lost - non_reader_lost;
      if (lost_now > 0 && lost_now < kBatch) saw_partial_batch = true;
      non_reader_lost = info.lines_lost;
      non_reader_sent = info.lines_sent;
    }
    for (int k = 0; k < 20 && reader.next_seq < seq && !reader.eof; ++k) {
      reader.poll();
      ep.pump(server, 1);
    }
  }

  // THEN the reader got every line, in order; the non-reader lost lines one
  // by one (part of a batch at a time) and was dropped after 100 in a row
  const auto st = server.stats();
  EXPECT_EQ(st.lines_published, batches * kBatch);
  EXPECT_EQ(reader.next_seq, seq);
  EXPECT_EQ(reader.lines, seq);
  EXPECT_EQ(reader.bad, 0U);
  EXPECT_FALSE(reader.eof);
  EXPECT_EQ(st.clients_dropped, 1U);
  EXPECT_EQ(st.lines_lost, TelemetryServer::kMaxLostInARow);
  EXPECT_TRUE(saw_partial_batch);
  EXPECT_GT(st.max_client_pending_bytes, 8U * 1024U - 400U);
  ASSERT_EQ(server.clients().size(), 1U);
  EXPECT_EQ(server.clients()[0].lines_lost, 0U);
  EXPECT_EQ(server.clients()[0].lines_sent, seq);

  // What the non-reader got is whole lines 0, 1, 2, ... without a gap, then the end.
  std::string acc;
  for (int i = 0; i < 100 && drain(non_reader.get(), acc); ++i) {
  }
  ASSERT_FALSE(acc.empty());
  EXPECT_EQ(acc.back(), '\n');
  std::uint64_t expect = 0;
  for (std::size_t start = 0, nl = acc.find('\n'); nl != std::string::npos;
       start = nl + 1, nl = acc.find('\n', start)) {
    EXPECT_EQ(json::parse(acc.substr(start, nl - start)).at("seq").get<std::uint64_t>(), expect);
    ++expect;
  }
  // Every line up to the drop was given to it or lost; the drop came within
  // the last batch; what it was given and did not receive was in its buffer.
  ASSERT_LE(non_reader_sent + TelemetryServer::kMaxLostInARow, seq);
  EXPECT_LT(seq - (non_reader_sent + TelemetryServer::kMaxLostInARow), static_cast<std::uint64_t>(kBatch));
  EXPECT_LE(expect, non_reader_sent);
  EXPECT_LE((non_reader_sent - expect) * 400, 8U * 1024U);
  std::uint64_t received = acc.size() + reader.bytes;
  EXPECT_EQ(st.bytes_sent, received);
}

TEST(TelemetryServer, HalfClosedClientStillReceivesAndHangUpRemovesIt) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  TelemetryServer server(ep.get(), path, 0664, 8, 64 * 1024);
  Fd client = connect_client(path);
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  ASSERT_EQ(server.stats().clients, 1U);

  // `socat`-style: the client is done sending but still listens.
  ASSERT_EQ(::send(client.get(), "hello\n", 6, MSG_NOSIGNAL), 6);
  ASSERT_EQ(::shutdown(client.get(), SHUT_WR), 0);
  for (int i = 0; i < 10; ++i) ep.pump(server, 5);
  EXPECT_EQ(server.stats().clients, 1U);
  EXPECT_EQ(server.stats().input_bytes_discarded, 6U);

  server.publish("{\"seq\":0}\n");
  std::string acc;
  for (int i = 0; i < 100 && acc.empty(); ++i) {
    ASSERT_TRUE(drain(client.get(), acc));
    if (acc.empty()) ::usleep(1000);
  }
  EXPECT_EQ(acc, "{\"seq\":0}\n");

  client.reset();
  for (int i = 0; i < 100 && server.stats().clients > 0; ++i) ep.pump(server, 10);
  EXPECT_EQ(server.stats().clients, 0U);
  EXPECT_EQ(server.stats().clients_closed, 1U);
  EXPECT_EQ(server.stats().clients_dropped, 0U);
  server.publish("{\"seq\":1}\n");  // nobody there: fine
  EXPECT_EQ(server.stats().lines_published, 2U);
}

TEST(TelemetryServer, OutOfFdsPausesListeningInsteadOfSpinning) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  TelemetryServer server(ep.get(), path, 0664, 8, 64 * 1024);

  // Leave exactly one free descriptor: the lowest free one.
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved), 0);
  const int probe = ::dup(0);
  ASSERT_GE(probe, 0);
  ::close(probe);
  rlimit tight = saved;
  tight.rlim_cur = static_cast<rlim_t>(probe) + 1;
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &tight), 0);
  Fd client;
  std::uint64_t errors = 0;
  int events_while_paused = -1;
  try {
    client = connect_client(path);  // takes the last descriptor
    ep.pump(server, 100);           // accept() fails with EMFILE
    errors = server.stats().accept_errors;
    events_while_paused = ep.pump(server, 20);
  } catch (...) {
    ::setrlimit(RLIMIT_NOFILE, &saved);
    throw;
  }
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &saved), 0);
  EXPECT_EQ(errors, 1U);
  EXPECT_EQ(events_while_paused, 0) << "the pending connection must not wake the loop while out of fds";
  EXPECT_EQ(server.stats().clients, 0U);

  // The next publish listens again and the queued connection is served.
  server.publish("{\"seq\":0}\n");
  for (int i = 0; i < 100 && server.stats().clients < 1; ++i) ep.pump(server, 10);
  EXPECT_EQ(server.stats().clients, 1U);
  server.publish("{\"seq\":1}\n");
  std::string acc;
  for (int i = 0; i < 100 && acc.empty(); ++i) {
    ASSERT_TRUE(drain(client.get(), acc));
    if (acc.empty()) ::usleep(1000);
  }
  EXPECT_EQ(acc, "{\"seq\":1}\n");
}

TEST(TelemetryServer, SocketHasItsModeAndIsUnlinkedOnDestruction) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  {
    TelemetryServer server(ep.get(), path, 0664, 8, 64 * 1024);
    struct stat st{};
    ASSERT_EQ(::lstat(path.c_str(), &st), 0);
    EXPECT_TRUE(S_ISSOCK(st.st_mode));
    EXPECT_EQ(st.st_mode & 0777, 0664U);
    EXPECT_EQ(server.path(), path);
    EXPECT_TRUE(server.owns(server.listen_fd()));
    EXPECT_FALSE(server.handle_event(9999, EPOLLIN));
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_THROW(TelemetryServer(ep.get(), path, 0664, 0, 1024), std::invalid_argument);
  EXPECT_THROW(TelemetryServer(ep.get(), path, 0664, 8, 0), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
