// The telemetry socket server under load: twenty clients, slow and hostile ones
// among them, and the client limit, over real AF_UNIX sockets.
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "telemetry_server_harness.hpp"

namespace {

using namespace tank::test::telemetry_server;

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

  // Clients 2..5 read in bursts: they stop for 320 KiB of lines at a time,
  // more than the kernel's socket buffer holds (about 208 KiB) and less than
  // it and the server's buffer (kCap) together, so the server's own buffer
  // and the EPOLLOUT path carry them without a loss. In bytes, not lines, so
  // that a longer line (a new field) keeps the test's premise. The others
  // read after every line.
  auto bursty = [](std::size_t idx) { return idx >= 2 && idx <= 5; };
  constexpr std::size_t kBurstBytes = 320 * 1024;
  std::size_t published_bytes = 0;

  constexpr std::uint64_t kLines = 5000;
  std::size_t line_bytes_max = 0;
  std::size_t non_reader_max_pending = 0;
  bool non_reader_seen_full = false;
  std::string garbage(512, '\0');
  for (std::size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>(i * 37 + 11);

  for (std::uint64_t seq = 0; seq < kLines; ++seq) {
    const std::string line = encode_telemetry_line(typical_sample(seq), seq, kTiming);
    line_bytes_max = std::max(line_bytes_max, line.size());
    const bool burst_pause = (published_bytes / kBurstBytes) % 2 == 1;
    published_bytes += line.size();
    server.publish(line);

    // The hostile client: garbage, all the time (and it reads too).
    (void)::send(clients[kGarbage].fd.get(), garbage.data(), garbage.size(), MSG_DONTWAIT | MSG_NOSIGNAL);

    ep.pump(server);
    for (std::size_t idx = 0; idx < kClients; ++idx) {
      if (idx == kNonReader) continue;
      if (bursty(idx) && burst_pause) continue;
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


// The per-user limits with injected credentials (runs as any user): one uid
// holding 64 connections gets 16; other users share what is not kept for
// root and the monitor's user, who still connect.
TEST(TelemetryServer, OneUserIsCappedAndSlotsAreKeptForRootAndTheMonitor) {
  TempDir dir;
  Epoll ep;
  const std::string path = dir.file("t.sock");
  TelemetryServer server(ep.get(), path, 0666, 64, 64 * 1024);
  uid_t next_uid = 65534;
  tank::daemon::TelemetryPeerLimits limits;
  limits.per_uid_max = 16;
  limits.reserved_clients = 8;
  limits.reserved_uids = {0, 990};
  limits.reserved_names = "root and tank-monitor";
  limits.peer_uid = [&next_uid](int) { return std::optional<uid_t>(next_uid); };
  server.set_peer_limits(limits);

  std::vector<Fd> held;
  // Connects as `uid`; returns the refusal ("" when accepted).
  auto connect_as = [&](uid_t uid) {
    next_uid = uid;
    const auto refused_before = server.stats().clients_refused;
    const auto before = server.stats().clients_accepted + refused_before;
    Fd fd = connect_client(path);
    for (int i = 0; i < 1000 && server.stats().clients_accepted + server.stats().clients_refused == before; ++i) {
      ep.pump(server, 5);
    }
    if (server.stats().clients_refused == refused_before) {
      held.push_back(std::move(fd));
      return std::string();
    }
    std::string acc;
    for (int i = 0; i < 100 && drain(fd.get(), acc); ++i) ::usleep(1000);
    return acc.empty() ? std::string("<refused without a message>") : acc;
  };
  std::size_t refused = 0;
  std::string last;
  for (int i = 0; i < 64; ++i) {
    const std::string r = connect_as(65534);
    if (!r.empty()) {
      ++refused;
      last = r;
    }
  }
  EXPECT_EQ(refused, 48U);
  EXPECT_EQ(last, "{\"error\":\"too many telemetry clients (max 16 per user)\"}\n");
  EXPECT_EQ(server.stats().clients, 16U);
  for (uid_t uid : {1000U, 1001U}) {
    for (int i = 0; i < 16; ++i) EXPECT_EQ(connect_as(uid), "") << uid;
  }
  for (int i = 0; i < 8; ++i) EXPECT_EQ(connect_as(1002), "");
  EXPECT_EQ(server.stats().clients, 56U);
  EXPECT_EQ(connect_as(1003), "{\"error\":\"too many telemetry clients (max 64, 8 kept for root and tank-monitor)\"}\n");
  // The monitor's user and root: no per-user cap, up to max_clients.
  EXPECT_EQ(connect_as(990), "");
  for (int i = 0; i < 7; ++i) EXPECT_EQ(connect_as(0), "");
  EXPECT_EQ(server.stats().clients, 64U);
  EXPECT_EQ(connect_as(0), "{\"error\":\"too many telemetry clients (max 64)\"}\n");
  EXPECT_EQ(server.stats().clients_refused_per_user, 49U);
  // The reserved clients get telemetry like everyone.
  server.publish("{\"seq\":0}\n");
  std::string acc;
  for (int i = 0; i < 100 && acc.empty() && drain(held.back().get(), acc); ++i) ::usleep(1000);
  EXPECT_EQ(acc, "{\"seq\":0}\n");
}

}  // namespace
