// The journal mapping of tankd's log: priorities, fields, JOURNAL_STREAM.
// (The journal itself is exercised by the systemd boot test, hil.systemd_boot.)
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tank/daemon/journal.hpp"

namespace {

namespace journal = tank::daemon::journal;
using spdlog::level::level_enum;

TEST(Journal, PriorityOfEveryLevel) {
  EXPECT_EQ(journal::priority_of(level_enum::trace), 7);
  EXPECT_EQ(journal::priority_of(level_enum::debug), 7);
  EXPECT_EQ(journal::priority_of(level_enum::info), 6);
  EXPECT_EQ(journal::priority_of(level_enum::warn), 4);
  EXPECT_EQ(journal::priority_of(level_enum::err), 3);
  EXPECT_EQ(journal::priority_of(level_enum::critical), 2);
}

TEST(Journal, FieldsOfASafetyTransitionAndACommand) {
  journal::Fields t;
  t.event = journal::kSafetyTransition;
  t.state = "sensor_timeout";
  t.from = "running";
  t.cycle = 5208;
  EXPECT_EQ(journal::field_entries(t),
            (std::vector<std::string>{"TANKD_EVENT=safety_transition", "TANKD_STATE=sensor_timeout",
                                      "TANKD_FROM=running", "TANKD_CYCLE=5208"}));
  journal::Fields c;
  c.event = journal::kCommand;
  c.command = "set_setpoint";
  c.result = "accepted";
  c.peer_uid = 1000;
  c.peer_pid = 4242;
  c.extra = {{"KEY", "control.setpoint_m"}};
  EXPECT_EQ(journal::field_entries(c),
            (std::vector<std::string>{"TANKD_EVENT=command", "TANKD_COMMAND=set_setpoint", "TANKD_RESULT=accepted",
                                      "TANKD_PEER_UID=1000", "TANKD_PEER_PID=4242", "TANKD_KEY=control.setpoint_m"}));
  EXPECT_TRUE(journal::field_entries(journal::Fields{}).empty());
}

TEST(Journal, EventNamesAreTheDocumentedOnes) {
  EXPECT_EQ(journal::kSafetyTransition, "safety_transition");
  EXPECT_EQ(journal::kOverrun, "overrun");
  EXPECT_EQ(journal::kReload, "reload");
  EXPECT_EQ(journal::kCommand, "command");
  EXPECT_EQ(journal::kDriver, "driver");
  EXPECT_EQ(journal::kFaultDetected, "fault_detected");
}

TEST(Journal, JournalStreamMustNameThisVeryFd) {
  int p[2];
  ASSERT_EQ(::pipe(p), 0);
  struct stat st {};
  ASSERT_EQ(::fstat(p[1], &st), 0);
  const std::string mine = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  EXPECT_TRUE(journal::fd_matches_journal_stream(p[1], mine.c_str()));
  const std::string other_ino = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino + 1);
  EXPECT_FALSE(journal::fd_matches_journal_stream(p[1], other_ino.c_str()));
  EXPECT_FALSE(journal::fd_matches_journal_stream(p[1], nullptr));
  EXPECT_FALSE(journal::fd_matches_journal_stream(p[1], ""));
  EXPECT_FALSE(journal::fd_matches_journal_stream(p[1], (mine + "x").c_str()));
  EXPECT_FALSE(journal::fd_matches_journal_stream(p[1], "garbage"));
  ::close(p[0]);
  ::close(p[1]);
}

}  // namespace
