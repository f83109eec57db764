// The command server over a real AF_UNIX socket: framing, the 4 KiB line
// limit, busy, the client cap, backpressure, peers that disappear.
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "command_fixture.hpp"
#include "tank/sys/clock.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/command_server.hpp"

namespace {

using namespace tank::daemon::command_test;

// ---------------------------------------------------------------------------
// CommandServer over a real socket

TEST_F(CommandServerTest, RequestAndResponse) {
  start();
  Client c = connect();
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.35})"),
            R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.35})");
  ASSERT_EQ(forwarded_.size(), 1U);
  EXPECT_EQ(describe_rt(forwarded_[0]), "set_setpoint 0.35");
  EXPECT_EQ(request_response(c, R"({"cmd":"status"})"), kStatusOk);
  EXPECT_EQ(forwarded_.size(), 1U) << "status sends nothing to the RT thread";
  EXPECT_EQ(server_->stats().accepted, 1U);
  EXPECT_EQ(server_->stats().requests, 2U);
  EXPECT_EQ(server_->stats().forwarded, 1U);
  EXPECT_EQ(server_->stats().errors, 0U);
  EXPECT_EQ(server_->client_count(), 1U);
}

TEST_F(CommandServerTest, SocketFileHasTheRequestedModeAndIsUnlinkedOnDestruction) {
  start({::geteuid()}, {::getegid()}, 0660);
  struct stat st{};
  ASSERT_EQ(::lstat(socket_path_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0660U);
  Client c = connect();
  pump_for(std::chrono::milliseconds(20));
  server_.reset();
  EXPECT_FALSE(fs::exists(socket_path_));
  pollfd pfd{c.fd.get(), POLLIN, 0};
  ASSERT_EQ(::poll(&pfd, 1, 1000), 1);
  receive(c);
  EXPECT_TRUE(c.closed) << "the destructor closes its clients";
}

TEST_F(CommandServerTest, DestructorLeavesAReplacedSocketFileAlone) {
  start();
  // A successor daemon took over the path (stale file replaced): not ours to remove.
  ASSERT_EQ(::unlink(socket_path_.c_str()), 0);
  Fd successor = tank::ipc::listen_unix(socket_path_, 0660);
  server_.reset();
  EXPECT_TRUE(fs::exists(socket_path_));
}

TEST_F(CommandServerTest, RequestSentByteByByte) {
  start();
  Client c = connect();
  const std::string request = "{\"cmd\":\"set_mode\",\"value\":\"nominal\"}\n";
  for (char ch : request) {
    send_all(c, std::string_view(&ch, 1));
    pump_for(std::chrono::milliseconds(1));
    receive(c);
    if (ch != '\n') {
      ASSERT_EQ(c.reader.buffered_bytes(), 0U) << "answered before the line was complete";
    }
  }
  EXPECT_EQ(read_line(c), R"({"ok":true,"cmd":"set_mode","mode":"nominal"})");
  EXPECT_EQ(server_->stats().requests, 1U);
}

TEST_F(CommandServerTest, TwoRequestsInOneWriteAreAnsweredInOrder) {
  start();
  Client c = connect();
  send_all(c, "{\"cmd\":\"set_setpoint\",\"value\":0.3}\n{\"cmd\":\"status\"}\n");
  EXPECT_EQ(read_line(c), R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.3})");
  EXPECT_EQ(read_line(c), kStatusOk);
  ASSERT_EQ(forwarded_.size(), 1U);
  EXPECT_EQ(describe_rt(forwarded_[0]), "set_setpoint 0.3");
}

TEST_F(CommandServerTest, EmptyLinesAreIgnored) {
  start();
  Client c = connect();
  send_all(c, "\n\r\n   \n{\"cmd\":\"status\"}\n\n");
  EXPECT_EQ(read_line(c), kStatusOk);
  EXPECT_EQ(read_line(c, std::chrono::milliseconds(50)), std::nullopt);
  EXPECT_EQ(server_->stats().requests, 1U);
}

TEST_F(CommandServerTest, GarbageThenValidRequestOnTheSameConnection) {
  start();
  Client c = connect();
  EXPECT_EQ(request_response(c, "garbage"),
            err("invalid JSON: parse error at line 1, column 1: syntax error while parsing value - invalid "
                "literal; last read: 'g'"));
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.9})"),
            err("value must be in [0.05, 0.55], got 0.9"));
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.2})"),
            R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.2})");
  ASSERT_EQ(forwarded_.size(), 1U) << "rejected requests change nothing";
  EXPECT_EQ(server_->stats().requests, 3U);
  EXPECT_EQ(server_->stats().errors, 2U);
}

TEST_F(CommandServerTest, LineLongerThan4KiBGetsTheErrorAndIsClosed) {
  start();
  Client c = connect();
  // No newline at all: the server must not wait for one forever.
  send_all(c, std::string(5000, 'x'));
  EXPECT_EQ(read_line(c), err("request line longer than 4096 bytes"));
  EXPECT_TRUE(closed_by_server(c));
  pump_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server_->client_count(), 0U);
  EXPECT_EQ(server_->stats().lines_too_long, 1U);
  EXPECT_EQ(server_->stats().errors, 1U);
  EXPECT_TRUE(forwarded_.empty());
}

TEST_F(CommandServerTest, LineOfExactly4096BytesIsAccepted_4097IsNot) {
  start();
  Client c = connect();
  std::string request = R"({"cmd":"status"})";
  request.resize(4096, ' ');  // JSON allows trailing whitespace
  EXPECT_EQ(request_response(c, request), kStatusOk);
  request.push_back(' ');
  send_all(c, request + "\n{\"cmd\":\"status\"}\n");
  EXPECT_EQ(read_line(c), err("request line longer than 4096 bytes"));
  EXPECT_TRUE(closed_by_server(c)) << "nothing after the over-long line is handled";
}

TEST_F(CommandServerTest, FinalLineWithoutNewlineIsHandledAtShutdown) {
  start();
  Client c = connect();
  send_all(c, R"({"cmd":"status"})");
  ASSERT_EQ(::shutdown(c.fd.get(), SHUT_WR), 0);
  EXPECT_EQ(read_line(c), kStatusOk);
  EXPECT_TRUE(closed_by_server(c));
}

TEST_F(CommandServerTest, ForwardReturningFalseGivesBusy) {
  start();
  Client c = connect();
  forward_ok_ = false;
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.3})"), err("busy: command queue full, retry"));
  EXPECT_EQ(request_response(c, R"({"cmd":"status"})"), kStatusOk) << "no RtCommand, not affected";
  forward_ok_ = true;
  EXPECT_EQ(request_response(c, R"({"cmd":"set_setpoint","value":0.3})"),
            R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.3})");
  EXPECT_EQ(server_->stats().busy, 1U);
  EXPECT_EQ(server_->stats().forwarded, 1U);
  EXPECT_EQ(server_->stats().errors, 1U);
}

TEST_F(CommandServerTest, ManyClientsUpToTheCap) {
  start();
  std::vector<Client> clients;
  for (std::size_t i = 0; i < CommandServer::kMaxClients; ++i) clients.push_back(connect());
  pump_for(std::chrono::milliseconds(50));
  ASSERT_EQ(server_->client_count(), CommandServer::kMaxClients);
  Client extra = connect();
  EXPECT_EQ(read_line(extra), err("too many clients (32 connected), retry later"));
  EXPECT_TRUE(closed_by_server(extra));
  EXPECT_EQ(server_->stats().rejected_full, 1U);
  // Every admitted client is served, interleaved.
  for (auto& c : clients) send_all(c, "{\"cmd\":\"status\"}\n");
  for (auto& c : clients) EXPECT_EQ(read_line(c), kStatusOk);
  // A slot freed is a slot available.
  clients.pop_back();
  pump_for(std::chrono::milliseconds(50));
  EXPECT_EQ(server_->client_count(), CommandServer::kMaxClients - 1);
  Client again = connect();
  EXPECT_EQ(request_response(again, R"({"cmd":"status"})"), kStatusOk);
}

TEST_F(CommandServerTest, ClientThatDoesNotReadIsPausedNotDroppedAndGetsEveryResponse) {
  // Big responses so that the client's socket buffer and then the server's
  // bounded queue fill while the client does not read.
  const std::string pad(1000, 'p');
  start({::geteuid()}, {::getegid()}, 0660, [&pad](std::string_view line) {
    nlohmann::ordered_json o;
    o["ok"] = true;
    o["echo"] = std::string(line);
    o["pad"] = pad;
    return CommandResult{o.dump(), std::nullopt, true};
  });
  Client c = connect();
  constexpr int kRequests = 4000;  // ~4 MB of responses: far more than socket buffers hold
  std::string all;
  for (int i = 0; i < kRequests; ++i) all += std::to_string(i) + "\n";
  send_all(c, all);
  pump_for(std::chrono::milliseconds(200));
  EXPECT_GE(server_->stats().read_pauses, 1U);
  EXPECT_LT(server_->stats().requests, static_cast<std::uint64_t>(kRequests)) << "bounded: not all handled yet";
  EXPECT_EQ(server_->client_count(), 1U);
  for (int i = 0; i < kRequests; ++i) {
    const auto line = read_line(c);
    ASSERT_TRUE(line) << "response " << i << " missing";
    EXPECT_EQ(nlohmann::json::parse(*line).at("echo"), std::to_string(i));
  }
  EXPECT_EQ(server_->stats().requests, static_cast<std::uint64_t>(kRequests));
}

TEST_F(CommandServerTest, PeerDisappearingMidResponseIsCleanedUp) {
  start();
  {
    Client c = connect();
    send_all(c, "{\"cmd\":\"status\"}\n{\"cmd\":\"status\"}\n");
  }  // closed without reading
  pump_for(std::chrono::milliseconds(50));
  EXPECT_EQ(server_->client_count(), 0U);
  Client next = connect();
  EXPECT_EQ(request_response(next, R"({"cmd":"status"})"), kStatusOk);
}

// The per-user limits with injected credentials (runs as any user): another
// uid holding every slot it can leaves room for root.
TEST_F(CommandServerTest, OneUserIsCappedAndSlotsAreKeptForRoot) {
  start({0, 65534, 1000, 1001, 1002, 1003}, {});
  uid_t next_uid = 65534;
  server_->set_peer_lookup([&next_uid](int) { return tank::ipc::PeerCredentials{4242, next_uid, 4242}; });
  server_->set_reserved_uids({0});
  // Connects as `uid` and lets the server decide.
  auto connect_as = [&](uid_t uid) {
    next_uid = uid;
    const auto before = server_->stats().accepted + server_->stats().rejected_full;
    Client c = connect();
    for (int i = 0; i < 1000 && server_->stats().accepted + server_->stats().rejected_full == before; ++i) pump(5);
    return c;
  };
  std::vector<Client> held;
  for (std::size_t i = 0; i < CommandServer::kMaxClientsPerUid; ++i) held.push_back(connect_as(65534));
  EXPECT_EQ(server_->client_count(), CommandServer::kMaxClientsPerUid);
  Client over = connect_as(65534);
  EXPECT_EQ(read_line(over), err("too many clients (8 connected from uid 65534, max 8 per user), retry later"));
  // Other users share what is not kept for root: 32 - 8.
  for (uid_t uid : {1000U, 1001U}) {
    for (std::size_t i = 0; i < CommandServer::kMaxClientsPerUid; ++i) held.push_back(connect_as(uid));
  }
  ASSERT_EQ(server_->client_count(), CommandServer::kMaxClients - CommandServer::kReservedClients);
  Client shared_full = connect_as(1003);
  EXPECT_EQ(read_line(shared_full), err("too many clients (24 connected, 8 kept for root), retry later"));
  // Root still gets in, and is served, up to kMaxClients.
  std::vector<Client> roots;
  for (std::size_t i = 0; i < CommandServer::kReservedClients; ++i) roots.push_back(connect_as(0));
  EXPECT_EQ(request_response(roots.front(), R"({"cmd":"status"})"), kStatusOk);
  EXPECT_EQ(server_->client_count(), CommandServer::kMaxClients);
  Client full = connect_as(0);
  EXPECT_EQ(read_line(full), err("too many clients (32 connected), retry later"));
  EXPECT_EQ(server_->stats().rejected_full, 3U);
}

TEST_F(CommandServerTest, SilentAndTricklingClientsAreClosedAfterTheIdleTimeout) {
  start();
  Client silent = connect();
  Client trickler = connect();
  Client active = connect();
  pump_for(std::chrono::milliseconds(20));
  ASSERT_EQ(server_->client_count(), 3U);
  const std::int64_t t0 = tank::sys::monotonic_ns();
  send_all(trickler, R"({"cmd":)");
  EXPECT_EQ(request_response(active, R"({"cmd":"status"})"), kStatusOk);
  // Half the timeout later: nobody is closed.
  server_->expire(t0 + CommandServer::kIdleTimeoutNs / 2);
  pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server_->client_count(), 3U);
  // The trickler sends a byte more, never the end of the line: it is idle all the same.
  send_all(trickler, R"("st)");
  pump_for(std::chrono::milliseconds(20));
  // The active client's last request was handled after t0: it is not idle
  // at t0 + timeout, the other two are.
  server_->expire(t0 + CommandServer::kIdleTimeoutNs + 1);
  const std::string idle = err("idle for more than 10 s (no complete request line, no response read); closed");
  EXPECT_EQ(read_line(silent), idle);
  EXPECT_EQ(read_line(trickler), idle);
  EXPECT_TRUE(closed_by_server(silent));
  EXPECT_TRUE(closed_by_server(trickler));
  EXPECT_EQ(server_->client_count(), 1U);
  EXPECT_EQ(server_->stats().idle_closed, 2U);
  EXPECT_EQ(request_response(active, R"({"cmd":"status"})"), kStatusOk);
}

}  // namespace
