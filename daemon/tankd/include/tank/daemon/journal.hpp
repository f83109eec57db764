// tankd's log: spdlog on the I/O thread, to the journal natively when stderr
// is the journal, else to stderr as before.
//
// Under systemd with StandardError=journal, systemd sets JOURNAL_STREAM to
// "DEVICE:INODE" of that stream (systemd.exec(5)); when it matches fd 2,
// every line goes through sd_journal_sendv with PRIORITY= from the level
// (trace/debug 7, info 6, warn 4, error 3, critical 2), SYSLOG_IDENTIFIER=
// and, for the events operators filter by, these fields:
//
//   TANKD_EVENT   safety_transition | overrun | reload | command | driver | fault_detected |
//                 babbling | fault_isolated | acknowledged
//   TANKD_STATE   the safety state after the event (safety_transition; also
//                 the state at an overrun)
//   TANKD_FROM    the state before (safety_transition)
//   TANKD_CYCLE   the loop cycle of the event
//   TANKD_COMMAND the command name (command), TANKD_RESULT (command, reload:
//                 applied | rejected | accepted; command: suppressed on the
//                 rate limit's summary, with TANKD_SUPPRESSED the count),
//                 TANKD_PEER_UID, TANKD_PEER_PID (commands over control.sock:
//                 the peer's SO_PEERCRED)
//   TANKD_SKIPPED overrun: cycles skipped in the report's window
//   TANKD_FAULT_CLASS, TANKD_SENSOR_CHECK, TANKD_ALPHA, TANKD_LEAK_FLOW_M3_S,
//   TANKD_SENSOR_OFFSET_M, TANKD_ISOLATION_DELAY_S  fault_isolated (the
//                 magnitude of its class only); acknowledged: TANKD_FROM (the
//                 state released), TANKD_FAULT_CLASS (the class cleared)
//
//   journalctl -u tankd -p warning
//   journalctl -u tankd TANKD_EVENT=safety_transition -o verbose
//
// Only the I/O thread logs (the RT thread's events come through its ring).
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <spdlog/spdlog.h>

namespace tank::daemon::journal {

// The TANKD_EVENT values.
inline constexpr std::string_view kSafetyTransition = "safety_transition";
inline constexpr std::string_view kOverrun = "overrun";
inline constexpr std::string_view kReload = "reload";
inline constexpr std::string_view kCommand = "command";
inline constexpr std::string_view kDriver = "driver";
inline constexpr std::string_view kFaultDetected = "fault_detected";  // the law's fault detector (TANKD_RESULT detected/cleared)
inline constexpr std::string_view kBabbling = "babbling";  // a node babbling on the sensor's ID (TANKD_RESULT started/ended)
inline constexpr std::string_view kFaultIsolated = "fault_isolated";  // the diagnosis isolated a fault (TANKD_FAULT_CLASS, ...)
inline constexpr std::string_view kAcknowledged = "acknowledged";  // the operator released a latched state (TANKD_FROM)
inline constexpr std::string_view kExperiment = "experiment";  // an experiment started or ended (TANKD_RESULT started/<how it ended>)

// The structured fields of one log line. Empty members are not sent.
struct Fields {
  std::string_view event;
  std::string_view state;
  std::string_view from;
  std::optional<std::uint64_t> cycle;
  std::string_view command;
  std::string_view result;
  std::optional<uid_t> peer_uid;
  std::optional<pid_t> peer_pid;
  std::optional<std::uint64_t> skipped;
  // Further TANKD_* fields: {"NAME" (without the TANKD_ prefix), "value"}.
  std::vector<std::pair<std::string, std::string>> extra;
};

// The fields as "NAME=value" journal entries (MESSAGE, PRIORITY,
// SYSLOG_IDENTIFIER excluded), in a fixed order; for tests.
std::vector<std::string> field_entries(const Fields& f);

// PRIORITY= of a spdlog level (syslog(3) numbers).
int priority_of(spdlog::level::level_enum level) noexcept;

// True when fd 2 is the stream JOURNAL_STREAM names (device and inode).
bool stderr_is_journal();
// The same check on any fd against a JOURNAL_STREAM value ("DEV:INO"); for tests.
bool fd_matches_journal_stream(int fd, const char* journal_stream);

// A sink that writes each line as a journal entry (sd_journal_sendv), with
// the Fields of log_event() when the line comes from it. Falls back to
// stderr for a line the journal refuses.
std::shared_ptr<spdlog::sinks::sink> make_journal_sink(std::string syslog_identifier);

// tankd's logger: the journal sink when `to_journal`, else coloured stderr
// with timestamps (without them when INVOCATION_ID is set: a journal stamps
// the lines).
std::shared_ptr<spdlog::logger> make_logger(const std::string& name, bool to_journal);

// Logs `message` at `level` on the default logger with `fields` attached
// (the journal sink sends them; stderr shows the message only).
void log_event(spdlog::level::level_enum level, const Fields& fields, const std::string& message);

}  // namespace tank::daemon::journal
