// The telemetry socket server (many clients, slow and hostile ones, limits),
// over real AF_UNIX sockets in a temporary folder. The line it carries is
// tested in tests/ipc/telemetry_line_test.cpp.
// The server's harness: telemetry_server_harness.hpp.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "telemetry_server_harness.hpp"

namespace {

using namespace tank::test::telemetry_server;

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
