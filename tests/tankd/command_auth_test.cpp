// Who may command: SO_PEERCRED against control.allowed_uids/allowed_gids, the
// owner refused by empty lists, a refused peer reading why, and clients forked
// as another user (as root).
#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "command_fixture.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/command_server.hpp"

namespace {

using namespace tank::daemon::command_test;

// --- authorization ----------------------------------------------------------

TEST_F(CommandServerTest, OwnUidInAllowedUidsIsAccepted) {
  start({::geteuid()}, {}, 0660);
  Client c = connect();
  EXPECT_EQ(request_response(c, R"({"cmd":"status"})"), kStatusOk);
  EXPECT_EQ(server_->stats().refused, 0U);
}

TEST_F(CommandServerTest, OwnGidInAllowedGidsIsAccepted) {
  const uid_t other = ::geteuid() == 0 ? 12345 : 0;  // any uid but ours
  start({other}, {::getegid()}, 0660);
  Client c = connect();
  EXPECT_EQ(request_response(c, R"({"cmd":"status"})"), kStatusOk);
}

TEST_F(CommandServerTest, EmptyAllowListsRefuseEvenTheOwner) {
  start({}, {}, 0660);
  Client c = connect();
  send_all(c, "{\"cmd\":\"set_setpoint\",\"value\":0.3}\n");
  EXPECT_EQ(read_line(c), err("not authorized: uid " + std::to_string(::geteuid()) + " gid " +
                              std::to_string(::getegid()) + " is not in control.allowed_uids/allowed_gids"));
  EXPECT_TRUE(closed_by_server(c));
  EXPECT_TRUE(forwarded_.empty());
  EXPECT_EQ(server_->stats().refused, 1U);
  EXPECT_EQ(server_->stats().requests, 0U);
  EXPECT_EQ(server_->client_count(), 0U);
  ASSERT_EQ(notices_.size(), 1U);
  EXPECT_NE(notices_[0].find("refused pid"), std::string::npos) << notices_[0];
  // The refused connection lingers until the peer closes it.
  EXPECT_EQ(server_->lingering_count(), 1U);
  c.fd.reset();
  pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server_->lingering_count(), 0U);
}

TEST_F(CommandServerTest, RefusedPeerSendingAfterTheRefusalGetsNoEpipeAndReadsWhy) {
  start({}, {}, 0660);
  Client c = connect();
  const auto deadline = Clock::now() + kTimeout;
  while (server_->stats().refused == 0 && Clock::now() < deadline) pump(5);
  ASSERT_EQ(server_->stats().refused, 1U);
  // Refused already; the request must still go through rather than fail with EPIPE.
  const std::string request = "{\"cmd\":\"status\"}\n";
  EXPECT_EQ(::send(c.fd.get(), request.data(), request.size(), MSG_NOSIGNAL), static_cast<ssize_t>(request.size()))
      << std::strerror(errno);
  const auto line = read_line(c);
  ASSERT_TRUE(line);
  EXPECT_TRUE(line->starts_with(R"({"ok":false,"error":"not authorized: uid )")) << *line;
  EXPECT_TRUE(closed_by_server(c)) << "end-of-file after the refusal";
  EXPECT_EQ(server_->stats().requests, 0U) << "nothing from a refused peer is handled";
}

TEST_F(CommandServerTest, LingeringRefusedPeersAreBounded) {
  start({}, {}, 0660);
  std::vector<Client> refused;
  for (std::size_t i = 0; i < CommandServer::kMaxLingering + 3; ++i) {
    refused.push_back(connect());
    pump_for(std::chrono::milliseconds(5));
  }
  pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server_->stats().refused, CommandServer::kMaxLingering + 3);
  EXPECT_EQ(server_->lingering_count(), CommandServer::kMaxLingering);
  // A refused peer that keeps sending is cut off after a bounded amount.
  Client& flood = refused.back();
  const std::string chunk(8192, 'x');
  for (int i = 0; i < 64 && server_->lingering_count() == CommandServer::kMaxLingering; ++i) {
    [[maybe_unused]] const ssize_t n = ::send(flood.fd.get(), chunk.data(), chunk.size(), MSG_NOSIGNAL);
    pump_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(server_->lingering_count(), CommandServer::kMaxLingering - 1);
}

// What a forked client running under another identity got.
struct ChildResult {
  std::string line;  // first response line, or "CHILD: <error>"
  int status{-1};
};

constexpr uid_t kNobody = 65534;

class CommandServerAuthTest : public CommandServerTest {
 protected:
  void SetUp() override {
    CommandServerTest::SetUp();
    if (::geteuid() != 0) {
      GTEST_SKIP() << "needs root: the client is a forked child that calls setuid(65534) to connect as another "
                      "user (running as uid "
                   << ::geteuid() << ")";
    }
  }

  // Forks a child that drops to uid/gid (no supplementary groups), connects,
  // sends `request` and reports the first line it receives through a pipe,
  // while the parent runs the server's loop.
  ChildResult run_child_as(uid_t uid, gid_t gid, const std::string& request) {
    int p[2];
    if (::pipe2(p, O_CLOEXEC) != 0) return {"pipe failed", -1};
    const pid_t pid = ::fork();
    if (pid < 0) return {"fork failed", -1};
    if (pid == 0) {
      ::close(p[0]);
      child_main(p[1], socket_path_.c_str(), uid, gid, request);  // never returns
    }
    ::close(p[1]);
    Fd out(p[0]);
    set_nonblocking(out.get());
    ChildResult r;
    const auto deadline = Clock::now() + kTimeout;
    for (;;) {
      pump(5);
      char buf[4096];
      const ssize_t n = ::read(out.get(), buf, sizeof buf);
      if (n > 0) {
        r.line.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      if (n == 0) break;  // child exited
      if (Clock::now() >= deadline) {
        ::kill(pid, SIGKILL);
        r.line += "<timeout>";
        break;
      }
    }
    ::waitpid(pid, &r.status, 0);
    return r;
  }

  static void set_nonblocking(int fd) { tank::ipc::set_nonblocking(fd); }

  [[noreturn]] static void child_main(int out, const char* path, uid_t uid, gid_t gid, const std::string& request) {
    auto report = [out](const std::string& s) {
      [[maybe_unused]] const ssize_t n = ::write(out, s.data(), s.size());
    };
    if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(uid) != 0) {
      report(std::string("CHILD: cannot drop privileges: ") + std::strerror(errno));
      ::_exit(2);
    }
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path, sizeof addr.sun_path - 1);
    if (fd < 0 || ::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      report(std::string("CHILD: connect: ") + std::strerror(errno));
      ::_exit(3);
    }
    const std::string line = request + "\n";
    // Even when the server has refused it already, the send must succeed
    // (the refused connection lingers): a failure is reported.
    std::string send_error;
    if (::send(fd, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
      send_error = std::strerror(errno);
    }
    std::string got;  // stays empty when no whole line comes within 5 s
    tank::ipc::LineReader reader(fd, 1U << 20);
    reader.next(got, Clock::now() + std::chrono::seconds(5));
    if (!send_error.empty()) {
      report("CHILD: send: " + send_error + "; got: " + got);
      ::_exit(4);
    }
    report(got);
    ::_exit(0);
  }

  void start_for_children(std::vector<uid_t> uids, std::vector<gid_t> gids) {
    // 0666: the file system lets anyone connect; SO_PEERCRED decides.
    start(std::move(uids), std::move(gids), 0666);
  }
};

TEST_F(CommandServerAuthTest, OtherUidIsRefused) {
  start_for_children({0}, {0});
  const ChildResult r = run_child_as(kNobody, kNobody, R"({"cmd":"set_setpoint","value":0.3})");
  EXPECT_EQ(r.line, err("not authorized: uid 65534 gid 65534 is not in control.allowed_uids/allowed_gids"));
  EXPECT_TRUE(WIFEXITED(r.status) && WEXITSTATUS(r.status) == 0) << r.status;
  EXPECT_TRUE(forwarded_.empty()) << "a refused peer changes nothing";
  EXPECT_EQ(server_->stats().refused, 1U);
  EXPECT_EQ(server_->stats().requests, 0U);
  EXPECT_EQ(server_->client_count(), 0U);
  pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server_->lingering_count(), 0U) << "closed once the child closed its end";
}

TEST_F(CommandServerAuthTest, SameRequestIsAcceptedWhenItsUidIsAllowed) {
  start_for_children({0, kNobody}, {0});
  const ChildResult r = run_child_as(kNobody, kNobody, R"({"cmd":"set_setpoint","value":0.3})");
  EXPECT_EQ(r.line, R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.3})");
  ASSERT_EQ(forwarded_.size(), 1U);
  EXPECT_EQ(describe_rt(forwarded_[0]), "set_setpoint 0.3");
  EXPECT_EQ(server_->stats().refused, 0U);
}

TEST_F(CommandServerAuthTest, SameRequestIsAcceptedWhenItsGidIsAllowed) {
  start_for_children({0}, {0, kNobody});
  const ChildResult r = run_child_as(kNobody, kNobody, R"({"cmd":"set_setpoint","value":0.3})");
  EXPECT_EQ(r.line, R"({"ok":true,"cmd":"set_setpoint","setpoint_m":0.3})");
  EXPECT_EQ(forwarded_.size(), 1U);
}

TEST_F(CommandServerAuthTest, GroupOfTheUsersAccountIsAllowedViaTheGroupDatabase) {
  // The child runs with a gid that is in no list, but its user's account
  // (getpwuid_r + getgrouplist) has a group that is.
  passwd pw{};
  passwd* found = nullptr;
  char buf[16384];
  if (::getpwuid_r(kNobody, &pw, buf, sizeof buf, &found) != 0 || found == nullptr) {
    GTEST_SKIP() << "no passwd entry for uid 65534 on this system";
  }
  const gid_t account_gid = pw.pw_gid;
  const gid_t stray_gid = 54321;
  ASSERT_NE(account_gid, stray_gid);
  start_for_children({0}, {account_gid});
  const ChildResult r = run_child_as(kNobody, stray_gid, R"({"cmd":"status"})");
  EXPECT_EQ(r.line, kStatusOk);

  // And without that group in the list, the same child is refused.
  server_.reset();
  start_for_children({0}, {0});
  const ChildResult refused = run_child_as(kNobody, stray_gid, R"({"cmd":"status"})");
  EXPECT_EQ(refused.line, err("not authorized: uid 65534 gid 54321 is not in control.allowed_uids/allowed_gids"));
}

TEST(CommandAuthorization, Rule) {
  using tank::daemon::peer_authorized;
  using tank::ipc::PeerCredentials;
  EXPECT_TRUE(peer_authorized(PeerCredentials{1, 1000, 1000}, {1000}, {}));
  EXPECT_TRUE(peer_authorized(PeerCredentials{1, 1000, 1000}, {}, {1000}));
  EXPECT_FALSE(peer_authorized(PeerCredentials{1, 1000, 1000}, {}, {}));
  EXPECT_FALSE(peer_authorized(PeerCredentials{1, 1000, 1000}, {0}, {0}));
}

TEST(CommandAuthorization, AllowedGidsDefaultToTheDaemonsGroup) {
  tank::config::CommandConfig c;
  EXPECT_EQ(tank::daemon::resolve_allowed_gids(c), std::vector<gid_t>{::getegid()});
  c.allowed_gids = std::vector<std::uint32_t>{};
  EXPECT_TRUE(tank::daemon::resolve_allowed_gids(c).empty()) << "an explicit empty list means none";
  c.allowed_gids = std::vector<std::uint32_t>{5, 7};
  EXPECT_EQ(tank::daemon::resolve_allowed_gids(c), (std::vector<gid_t>{5, 7}));
  EXPECT_EQ(tank::daemon::resolve_allowed_uids(c), std::vector<uid_t>{0});
}

}  // namespace
