// tankctl record: the raw telemetry (NDJSON) to a file or stdout, then a
// summary (lines, seq gaps, malformed lines).
//
// Each line goes out with one write(2) of the whole line (NdjsonFile):
// a record killed at any moment, SIGKILL included, leaves whole lines only.
// SIGPIPE is ignored; EPIPE (the reader closed, e.g. `record - | head -1`)
// ends the recording like SIGINT does, with the summary and exit 0. Any other
// write error is exit 74.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>

#include "tank/sys/exit_codes.hpp"
#include "tank/sys/fd.hpp"
#include "ndjson_file.hpp"
#include "tankctl.hpp"
#include "telemetry_stream.hpp"

namespace tank::tankctl {

namespace {

using Clock = ipc::LineReader::Clock;
using Result = ipc::LineReader::Result;

// FILE "-" is stdout (the summary then goes to stderr). Without a duration
// it records until SIGINT/SIGTERM or until tankd stops.
int run_record(const std::string& path, const std::string& file, std::optional<double> duration_s) {
  ipc::Client client(path);
  NdjsonFile output(file);
  const std::string& shown = output.shown();
  std::FILE* report = output.is_stdout() ? stderr : stdout;
  // EPIPE instead of death by SIGPIPE: the summary is still printed.
  std::signal(SIGPIPE, SIG_IGN);
  install_stop_handlers();
  const auto start = Clock::now();
  std::optional<Clock::time_point> deadline;
  if (duration_s) {
    deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(*duration_s));
  }
  SeqTracker seqs;
  std::uint64_t lines = 0;
  std::uint64_t malformed = 0;
  std::string line;
  std::string end_note;
  bool stream_lost = false;
  bool last_stopped = false;
  bool output_closed = false;
  {
    for (;;) {
      const auto r = client.read_line(line, deadline, stop_check());
      if (r == Result::timeout) break;
      if (r == Result::interrupted) {
        end_note = " (interrupted)";
        break;
      }
      if (r == Result::eof) {
        if (last_stopped) {
          end_note = " (tankd stopped)";
        } else {
          end_note = " (tankd closed the stream early)";
          stream_lost = true;
        }
        break;
      }
      const json j = json::parse(line, nullptr, false);
      if (j.is_discarded() || !j.is_object()) {
        ++malformed;
        last_stopped = false;
      } else {
        check_server_error(j);
        seqs.see(j);
        last_stopped = is_stopped_line(j);
      }
      line.push_back('\n');
      if (!output.write_line(line)) {
        end_note = " (output closed)";
        output_closed = true;
        break;
      }
      ++lines;
    }
  }
  // The lines are written already; close() reports a deferred error (NFS, quota).
  output.close();

  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::fprintf(report, "recorded %llu lines in %.1f s to %s%s\n", static_cast<unsigned long long>(lines), elapsed,
               shown.c_str(), end_note.c_str());
  if (seqs.gaps == 0) {
    std::fprintf(report, "seq gaps: none\n");
  } else {
    std::fprintf(report, "seq gaps: %llu (%llu lines missing, first after seq %llu)\n",
                 static_cast<unsigned long long>(seqs.gaps), static_cast<unsigned long long>(seqs.missing),
                 static_cast<unsigned long long>(*seqs.first_gap_after));
  }
  if (malformed > 0) std::fprintf(report, "malformed lines: %llu\n", static_cast<unsigned long long>(malformed));
  // The reader went away: the recording it wanted is complete (exit 0).
  if (stream_lost && !output_closed) {
    throw Failure(sys::kExitIo, "telemetry stream " + path + " ended" +
                                    (duration_s ? " before the duration was over" : " without tankd's stopped line"));
  }
  return sys::kExitOk;
}

struct RecordOptions {
  std::string file;
  std::optional<double> duration_s;
};

}  // namespace

void add_record(CLI::App& app, Commands& out) {
  auto* record = app.add_subcommand("record", "Write raw telemetry (NDJSON) to FILE (- for stdout) until interrupted");
  auto o = std::make_shared<RecordOptions>();
  record->add_option("FILE", o->file, "Output file, or - for stdout")->required();
  record->add_option("--duration", o->duration_s, "Stop after this many seconds (default: until SIGINT/SIGTERM)")
      ->check(CLI::Validator(
          [](const std::string& v) {
            char* end = nullptr;
            const double d = std::strtod(v.c_str(), &end);
            return end != v.c_str() && *end == '\0' && std::isfinite(d) && d > 0.0
                       ? std::string()
                       : "must be a number of seconds > 0, got " + v;
          },
          "S>0"));
  out.push_back({record, [o](const Sockets& s) { return run_record(s.telemetry, o->file, o->duration_s); }});
}

}  // namespace tank::tankctl
