#include "tank/daemon/journal.hpp"

#include <sys/stat.h>
#include <sys/uio.h>
#include <systemd/sd-journal.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

namespace tank::daemon::journal {

namespace {

// The fields of the line being logged by log_event() on this thread (the
// sinks run synchronously in the logging thread).
thread_local const Fields* t_current = nullptr;

class JournalSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  explicit JournalSink(std::string identifier) : identifier_("SYSLOG_IDENTIFIER=" + std::move(identifier)) {}

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    std::vector<std::string> entries;
    entries.reserve(12);
    entries.push_back("MESSAGE=" + std::string(msg.payload.data(), msg.payload.size()));
    entries.push_back("PRIORITY=" + std::to_string(priority_of(msg.level)));
    entries.push_back(identifier_);
    if (t_current != nullptr) {
      for (auto& e : field_entries(*t_current)) entries.push_back(std::move(e));
    }
    std::vector<iovec> iov(entries.size());
    for (std::size_t i = 0; i < entries.size(); ++i) {
      iov[i].iov_base = entries[i].data();
      iov[i].iov_len = entries[i].size();
    }
    if (::sd_journal_sendv(iov.data(), static_cast<int>(iov.size())) < 0) {
      // The journal refused it (gone, or the line is too big): not lost.
      const auto level = spdlog::level::to_string_view(msg.level);
      std::fprintf(stderr, "%.*s: %.*s\n", static_cast<int>(level.size()), level.data(),
                   static_cast<int>(msg.payload.size()), msg.payload.data());
    }
  }
  void flush_() override {}

 private:
  std::string identifier_;
};

}  // namespace

int priority_of(spdlog::level::level_enum level) noexcept {
  switch (level) {
    case spdlog::level::trace:
    case spdlog::level::debug: return 7;     // LOG_DEBUG
    case spdlog::level::info: return 6;      // LOG_INFO
    case spdlog::level::warn: return 4;      // LOG_WARNING
    case spdlog::level::err: return 3;       // LOG_ERR
    case spdlog::level::critical: return 2;  // LOG_CRIT
    default: return 6;
  }
}

std::vector<std::string> field_entries(const Fields& f) {
  std::vector<std::string> out;
  auto add = [&out](const char* name, std::string_view value) {
    if (!value.empty()) out.push_back(std::string("TANKD_") + name + "=" + std::string(value));
  };
  add("EVENT", f.event);
  add("STATE", f.state);
  add("FROM", f.from);
  if (f.cycle) add("CYCLE", std::to_string(*f.cycle));
  add("COMMAND", f.command);
  add("RESULT", f.result);
  if (f.peer_uid) add("PEER_UID", std::to_string(*f.peer_uid));
  if (f.peer_pid) add("PEER_PID", std::to_string(*f.peer_pid));
  if (f.skipped) add("SKIPPED", std::to_string(*f.skipped));
  for (const auto& [name, value] : f.extra) add(name.c_str(), value);
  return out;
}

bool fd_matches_journal_stream(int fd, const char* journal_stream) {
  if (journal_stream == nullptr || *journal_stream == '\0') return false;
  unsigned long long dev = 0;
  unsigned long long ino = 0;
  char tail = 0;
  if (std::sscanf(journal_stream, "%llu:%llu%c", &dev, &ino, &tail) != 2) return false;
  struct stat st {};
  if (::fstat(fd, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev && static_cast<unsigned long long>(st.st_ino) == ino;
}

bool stderr_is_journal() { return fd_matches_journal_stream(2, std::getenv("JOURNAL_STREAM")); }

std::shared_ptr<spdlog::sinks::sink> make_journal_sink(std::string syslog_identifier) {
  return std::make_shared<JournalSink>(std::move(syslog_identifier));
}

std::shared_ptr<spdlog::logger> make_logger(const std::string& name, bool to_journal) {
  if (to_journal) {
    auto logger = std::make_shared<spdlog::logger>(name, make_journal_sink(name));
    logger->set_pattern("%v");
    return logger;
  }
  auto logger = std::make_shared<spdlog::logger>(name, std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  logger->set_pattern(std::getenv("INVOCATION_ID") != nullptr ? "%^%l%$: %v" : "%Y-%m-%d %H:%M:%S.%e %^%l%$: %v");
  return logger;
}

void log_event(spdlog::level::level_enum level, const Fields& fields, const std::string& message) {
  spdlog::logger* logger = spdlog::default_logger_raw();
  if (logger == nullptr || !logger->should_log(level)) return;
  t_current = &fields;
  try {
    logger->log(spdlog::source_loc{}, level, spdlog::string_view_t(message.data(), message.size()));
  } catch (...) {
    // Logging must not take the I/O thread down.
  }
  t_current = nullptr;
}

}  // namespace tank::daemon::journal
