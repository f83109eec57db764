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

}  // namespace
