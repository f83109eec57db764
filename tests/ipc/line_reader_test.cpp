// tank::ipc's line reader and client over socket pairs and a Unix socket:
// lines split across reads, over-long lines skipped through their '\n', the
// deadline, the end of the stream, and the client's failures with their exit
// statuses.
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/ipc/client.hpp"
#include "tank/ipc/line_reader.hpp"
#include "tank/ipc/unix_socket.hpp"
#include "tank/sys/exit_codes.hpp"
#include "temp_dir.hpp"

namespace {

using namespace std::chrono_literals;
using tank::ipc::LineReader;
using tank::sys::Fd;
using Result = LineReader::Result;

struct Pair {
  Fd ours;
  Fd theirs;
  Pair() {
    int fds[2];
    EXPECT_EQ(::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds), 0);
    ours = Fd(fds[0]);
    theirs = Fd(fds[1]);
  }
  void send(std::string_view s) const {
    ASSERT_EQ(::send(theirs.get(), s.data(), s.size(), MSG_NOSIGNAL), static_cast<ssize_t>(s.size()));
  }
};

// Every whole line take() gives now; too_long as "<too long>".
std::vector<std::string> take_all(LineReader& r) {
  std::vector<std::string> out;
  std::string_view line;
  for (Result got = r.take(line); got != Result::none; got = r.take(line)) {
    out.emplace_back(got == Result::line ? std::string(line) : std::string("<too long>"));
  }
  return out;
}

TEST(LineReader, LinesSplitAcrossReadsAndSeveralInOneRead) {
  Pair p;
  LineReader r(p.ours.get(), 100);
  p.send("ab");
  ASSERT_GT(r.fill(), 0);
  EXPECT_TRUE(take_all(r).empty()) << "no '\\n' yet";
  EXPECT_EQ(r.buffered_bytes(), 2U);
  p.send("c\nd\n\nef");
  ASSERT_GT(r.fill(), 0);
  EXPECT_EQ(take_all(r), (std::vector<std::string>{"abc", "d", ""}));
  EXPECT_EQ(r.buffered_bytes(), 2U) << "\"ef\" waits for its '\\n'";
  p.send("g\n");
  ASSERT_GT(r.fill(), 0);
  EXPECT_EQ(take_all(r), (std::vector<std::string>{"efg"}));
  EXPECT_EQ(r.buffered_bytes(), 0U);
}

TEST(LineReader, ALineOfTheMaximumIsWholeOneByteMoreIsSkippedThroughItsNewline) {
  Pair p;
  LineReader r(p.ours.get(), 8);
  p.send("12345678\n123456789\nok\n");
  ASSERT_GT(r.fill(), 0);
  EXPECT_EQ(take_all(r), (std::vector<std::string>{"12345678", "<too long>", "ok"}));
}

TEST(LineReader, AnUnfinishedOverLongLineIsReportedOnceAndNotKept) {
  Pair p;
  LineReader r(p.ours.get(), 8);
  p.send("123456789");
  ASSERT_GT(r.fill(), 0);
  EXPECT_EQ(take_all(r), (std::vector<std::string>{"<too long>"}));
  EXPECT_EQ(r.buffered_bytes(), 0U) << "what is skipped is not buffered";
  p.send(std::string(1000, 'x'));
  ASSERT_GT(r.fill(), 0);
  EXPECT_TRUE(take_all(r).empty()) << "reported once";
  EXPECT_EQ(r.buffered_bytes(), 0U);
  p.send("xx\nnext\n");
  ASSERT_GT(r.fill(), 0);
  EXPECT_EQ(take_all(r), (std::vector<std::string>{"next"})) << "the rest of the long line is skipped";
}

TEST(LineReader, NextWaitsForTheDeadlineThenTimesOut) {
  Pair p;
  LineReader r(p.ours.get(), 100);
  std::string line;
  const auto start = LineReader::Clock::now();
  EXPECT_EQ(r.next(line, start + 50ms), Result::timeout);
  EXPECT_GE(LineReader::Clock::now() - start, 50ms);
  std::thread later([&p] {
    std::this_thread::sleep_for(20ms);
    p.send("late\n");
  });
  EXPECT_EQ(r.next(line, LineReader::Clock::now() + 5s), Result::line);
  EXPECT_EQ(line, "late");
  later.join();
}

TEST(LineReader, APastDeadlineStillCollectsWhatIsWaiting) {
  Pair p;
  LineReader r(p.ours.get(), 100);
  p.send("waiting\n");
  std::string line;
  EXPECT_EQ(r.next(line, LineReader::Clock::now() - 1s), Result::line);
  EXPECT_EQ(line, "waiting");
  EXPECT_EQ(r.next(line, LineReader::Clock::now() - 1s), Result::timeout);
}

TEST(LineReader, EndOfStreamAfterTheLastWholeLineDropsAnUnfinishedOne) {
  Pair p;
  LineReader r(p.ours.get(), 100);
  p.send("one\ntwo");
  p.theirs.reset();
  std::string line;
  EXPECT_EQ(r.next(line, std::nullopt), Result::line);
  EXPECT_EQ(line, "one");
  EXPECT_EQ(r.next(line, std::nullopt), Result::eof);
}

TEST(LineReader, InterruptedIsCheckedBeforeEachWait) {
  Pair p;
  LineReader r(p.ours.get(), 100);
  p.send("first\n");
  std::string line;
  bool stop = false;
  const auto interrupted = [&stop] { return stop; };
  EXPECT_EQ(r.next(line, std::nullopt, interrupted), Result::line) << "a buffered line comes first";
  stop = true;
  EXPECT_EQ(r.next(line, std::nullopt, interrupted), Result::interrupted);
}

TEST(LineReader, TooLongThroughNextAndResetStartsOver) {
  Pair p;
  LineReader r(p.ours.get(), 4);
  p.send("toolong\nok\n");
  std::string line;
  EXPECT_EQ(r.next(line, LineReader::Clock::now() + 1s), Result::too_long);
  EXPECT_EQ(r.next(line, LineReader::Clock::now() + 1s), Result::line);
  EXPECT_EQ(line, "ok");
  Pair q;
  p.send("half");
  ASSERT_GT(r.fill(), 0);
  r.reset(q.ours.get());
  EXPECT_EQ(r.buffered_bytes(), 0U);
  q.send("new\n");
  EXPECT_EQ(r.next(line, LineReader::Clock::now() + 1s), Result::line);
  EXPECT_EQ(line, "new");
}

// A command socket for one connection: it answers its first line with `reply`
// and closes it.
class OneShotServer {
 public:
  OneShotServer(const std::string& path, std::string reply)
      : listen_(tank::ipc::listen_unix(path, 0600)), reply_(std::move(reply)) {
    thread_ = std::thread([this] {
      const auto give_up = LineReader::Clock::now() + 5s;
      while (LineReader::Clock::now() < give_up) {
        const int c = ::accept4(listen_.get(), nullptr, nullptr, SOCK_CLOEXEC);
        if (c >= 0) {
          Fd conn(c);
          LineReader r(conn.get(), 4096);
          std::string request;
          if (r.next(request, LineReader::Clock::now() + 5s) == Result::line) {
            last_request_ = request;
            [[maybe_unused]] const ssize_t n = ::send(conn.get(), reply_.data(), reply_.size(), MSG_NOSIGNAL);
          }
          return;
        }
        if (errno != EAGAIN && errno != EINTR) return;
        std::this_thread::sleep_for(1ms);
      }
    });
  }
  ~OneShotServer() { join(); }
  // The request line it got, once it has answered.
  const std::string& request() {
    join();
    return last_request_;
  }

 private:
  void join() {
    if (thread_.joinable()) thread_.join();
  }

  Fd listen_;
  std::string reply_;
  std::string last_request_;
  std::thread thread_;
};

TEST(Client, RequestSendsOneLineAndReturnsTheReplyLine) {
  tank::test::TempDir dir;
  const std::string path = dir.file("control.sock");
  OneShotServer server(path, "{\"ok\":true,\"cmd\":\"status\"}\n");
  EXPECT_EQ(tank::ipc::request_line(path, R"({"cmd":"status"})"), R"({"ok":true,"cmd":"status"})");
  EXPECT_EQ(server.request(), R"({"cmd":"status"})");
}

TEST(Client, CommandTurnsARefusalIntoItsExitStatus) {
  tank::test::TempDir dir;
  const std::string path = dir.file("control.sock");
  {
    OneShotServer server(path, "{\"ok\":false,\"error\":\"setpoint 0.9 m is above 0.5 m\"}\n");
    try {
      tank::ipc::command(path, {{"cmd", "set_setpoint"}, {"value", 0.9}});
      ADD_FAILURE() << "a refusal must throw";
    } catch (const tank::ipc::ClientError& e) {
      EXPECT_EQ(e.exit_code(), tank::sys::kExitRefused);
      EXPECT_STREQ(e.what(), "tankd: setpoint 0.9 m is above 0.5 m");
    }
  }
  {
    OneShotServer server(path, "{\"ok\":false,\"error\":\"not authorized: uid 1000\"}\n");
    try {
      tank::ipc::command(path, {{"cmd", "status"}});
      ADD_FAILURE() << "a refusal must throw";
    } catch (const tank::ipc::ClientError& e) {
      EXPECT_EQ(e.exit_code(), tank::sys::kExitNoPerm);
    }
  }
}

TEST(Client, AMalformedReplyAndAClosedConnectionAreIoErrors) {
  tank::test::TempDir dir;
  const std::string path = dir.file("control.sock");
  {
    OneShotServer server(path, "[1,2]\n");
    try {
      tank::ipc::request(path, {{"cmd", "status"}});
      ADD_FAILURE() << "must throw";
    } catch (const tank::ipc::ClientError& e) {
      EXPECT_EQ(e.exit_code(), tank::sys::kExitIo);
      EXPECT_STREQ(e.what(), "malformed response from tankd: [1,2]");
    }
  }
  {
    OneShotServer server(path, "no newline");
    try {
      tank::ipc::request_line(path, "x");
      ADD_FAILURE() << "must throw";
    } catch (const tank::ipc::ClientError& e) {
      EXPECT_EQ(e.exit_code(), tank::sys::kExitIo);
      EXPECT_EQ(std::string(e.what()), "tankd closed " + path + " without a response");
    }
  }
}

TEST(Client, NoSocketIsUnavailableAndATooLongPathIsAUsageError) {
  tank::test::TempDir dir;
  const std::string path = dir.file("absent.sock");
  try {
    tank::ipc::Client c(path);
    ADD_FAILURE() << "must throw";
  } catch (const tank::ipc::ClientError& e) {
    EXPECT_EQ(e.exit_code(), tank::sys::kExitUnavailable);
    EXPECT_EQ(std::string(e.what()),
              "cannot connect to " + path + ": No such file or directory (is tankd running?)");
  }
  try {
    tank::ipc::Client c(dir.file(std::string(200, 'x')));
    ADD_FAILURE() << "must throw";
  } catch (const tank::ipc::ClientError& e) {
    EXPECT_EQ(e.exit_code(), tank::sys::kExitUsage);
  }
}

TEST(Client, ReadLineTurnsAnOverLongLineIntoAnIoError) {
  Pair p;
  tank::ipc::Client c(std::move(p.ours), "test.sock", 1024);
  p.send(std::string(2000, 'x') + "\n");
  std::string line;
  try {
    c.read_line(line, LineReader::Clock::now() + 1s);
    ADD_FAILURE() << "must throw";
  } catch (const tank::ipc::ClientError& e) {
    EXPECT_EQ(e.exit_code(), tank::sys::kExitIo);
    EXPECT_STREQ(e.what(), "test.sock: line longer than 1 KiB");
  }
}

}  // namespace
