// tankctl experiment run FILE [--out-dir DIR] and tankctl experiment abort:
// an experiment file played by the running tankd (its RT loop plays the
// schedule and the faults), its telemetry recorded to DIR/telemetry.ndjson
// until it ends, then the run folder (experiment_record.hpp) and one line
// saying how it ended.
//
// Exit status: 0 completed and passed; 1 the run failed (it ended otherwise:
// a safety state, another client's abort, a fault the plant refused; or a
// fault never took effect, each failure printed) or tankd refused the start;
// 78 the file has problems (each printed, with its key path); 130 SIGINT or
// SIGTERM (the abort is sent first, and the end and the folder recorded).
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "experiment_record.hpp"
#include "tank/experiment/run_compare.hpp"
#include "tank/experiment/run_figure.hpp"
#include "ndjson_file.hpp"
#include "tank/config/config.hpp"
#include "tank/sys/clock.hpp"
#include "tank/sys/exit_codes.hpp"
#include "tankctl.hpp"
#include "telemetry_stream.hpp"

namespace tank::tankctl {

namespace {

namespace fs = std::filesystem;
using Clock = ipc::LineReader::Clock;
using Result = ipc::LineReader::Result;

constexpr int kExitInterrupted = 128 + SIGINT;  // 130, as a shell reports Ctrl-C
// The control socket's longest request line (tankd's CommandStream::kMaxLineBytes).
constexpr std::size_t kMaxRequestBytes = 4096;
// After an abort, how long the end may take to show in telemetry (the loop ends it at its next cycle).
constexpr std::chrono::seconds kEndTimeout{5};

// A line's experiment object, or null.
const json& experiment_of(const json& line) {
  static const json none;
  if (!line.is_object()) return none;
  const auto it = line.find("experiment");
  return it != line.end() && it->is_object() ? *it : none;
}

std::uint64_t run_of(const json& e) {
  return e.contains("run") && e["run"].is_number_unsigned() ? e["run"].get<std::uint64_t>() : 0;
}

// DIR for a run without --out-dir: the experiment's stem and the UTC start.
std::string default_out_dir(const fs::path& file) {
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
  return file.stem().string() + "-" + stamp;
}

// The next telemetry line; SIGINT/SIGTERM interrupt the read once: after the
// abort is sent, the read waits for the end (bounded by `deadline`).
Result client_read(ipc::Client& client, std::string& line, const std::optional<Clock::time_point>& deadline,
                   bool already_interrupted) {
  static const std::function<bool()> never = [] { return false; };
  return client.read_line(line, deadline, already_interrupted ? never : stop_check());
}

int run_once(const Sockets& sockets, const std::string& file, std::string out_dir) {
  // The file: read and sent as its object; its problems are tankd's to name
  // (only the daemon knows its running configuration and driver).
  std::string text;
  try {
    text = config::read_text_file(file);
  } catch (const config::ConfigError& e) {
    throw Failure(sys::kExitConfig, e.what());
  }
  const json experiment = json::parse(text, nullptr, false);
  if (experiment.is_discarded() || !experiment.is_object()) {
    throw Failure(sys::kExitConfig, file + ": not a JSON object (an experiment file is one)");
  }
  const json request{{"cmd", "experiment_start"}, {"experiment", experiment}, {"origin", fs::path(file).stem().string()}};
  const std::string line_out = request.dump();
  if (line_out.size() + 1 > kMaxRequestBytes) {
    throw Failure(sys::kExitConfig, file + ": " + std::to_string(line_out.size()) +
                                        " bytes as one request, more than tankd's control socket takes (" +
                                        std::to_string(kMaxRequestBytes - 1) + ")");
  }
  if (out_dir.empty()) out_dir = default_out_dir(file);
  std::error_code ec;
  const bool dir_existed = fs::exists(out_dir, ec);
  fs::create_directories(out_dir, ec);
  if (ec) throw Failure(sys::kExitCantCreate, "cannot create " + out_dir + ": " + ec.message());
  const std::string telemetry_path = (fs::path(out_dir) / "telemetry.ndjson").string();

  // Telemetry first, so that no line of the experiment is missed.
  ipc::Client telemetry(sockets.telemetry);
  NdjsonFile output(telemetry_path);
  std::signal(SIGPIPE, SIG_IGN);
  install_stop_handlers();

  const std::int64_t started_wall_ns = sys::realtime_ns();
  const json reply = ipc::request(sockets.control, request);
  if (!reply["ok"].get<bool>()) {
    // Nothing ran: no run folder is left behind.
    output.close();
    fs::remove(telemetry_path, ec);
    if (!dir_existed) fs::remove(out_dir, ec);
    if (reply.contains("problems") && reply["problems"].is_array()) {
      std::fprintf(stderr, "tankctl: experiment rejected: %s: nothing was started:\n", file.c_str());
      for (const auto& p : reply["problems"]) {
        std::fprintf(stderr, "  %s\n", p.is_string() ? p.get<std::string>().c_str() : p.dump().c_str());
      }
      return sys::kExitConfig;
    }
    throw ipc::refusal(reply);
  }
  const std::uint64_t run = reply.value("run", std::uint64_t{0});
  const std::string name = reply.value("name", fs::path(file).stem().string());
  std::optional<ExperimentRecord> record;
  try {
    record.emplace(reply, file, text, started_wall_ns);
  } catch (const config::ConfigError& e) {
    // tankd took it, tankctl cannot judge it: stop it rather than run it unrecorded.
    (void)ipc::request(sockets.control, json{{"cmd", "experiment_abort"}});
    std::string why = "the run cannot be recorded, so it was aborted:";
    for (const auto& p : e.problems()) why += "\n  " + p;
    throw Failure(sys::kExitSoftware, why);
  }
  std::printf("experiment %s (run %llu) started: %g s, faults %s; recording to %s\n", name.c_str(),
              static_cast<unsigned long long>(run), reply.value("duration_s", 0.0),
              reply.value("faults", std::string("none")).c_str(), telemetry_path.c_str());
  std::fflush(stdout);

  std::uint64_t lines = 0;
  bool interrupted = false;
  std::optional<Clock::time_point> deadline;  // set once the abort is sent
  std::string ended;
  std::string state;
  double last_t_s = 0.0;
  std::string line;
  for (;;) {
    const Result r = client_read(telemetry, line, deadline, interrupted);
    if (r == Result::interrupted) {
      // Ctrl-C: the abort first, then the end is recorded (bounded).
      interrupted = true;
      const json abort = ipc::request(sockets.control, json{{"cmd", "experiment_abort"}});
      (void)abort;  // "nothing to abort": it ended meanwhile, which the stream shows
      deadline = Clock::now() + kEndTimeout;
      continue;
    }
    if (r == Result::timeout) throw Failure(sys::kExitIo, "the experiment's end did not show in telemetry in time");
    if (r == Result::eof) {
      output.close();
      throw Failure(sys::kExitIo, "telemetry stream " + sockets.telemetry + " ended before the experiment did");
    }
    const json j = json::parse(line, nullptr, false);
    check_server_error(j);
    const json& e = experiment_of(j);
    if (run_of(e) != run) continue;  // before the loop took it
    line.push_back('\n');
    if (!output.write_line(line)) throw Failure(sys::kExitIo, "write " + telemetry_path + ": the reader closed");
    ++lines;
    const bool active = e.value("active", false);
    if (active) {
      if (e.contains("t_s") && e["t_s"].is_number()) last_t_s = e["t_s"].get<double>();
      record->add(j);
      continue;
    }
    ended = e.value("ended", std::string("unknown"));
    state = j.value("state", std::string("unknown"));
    break;
  }
  output.close();

  const char* lines_note = lines == 1 ? "line" : "lines";
  std::string how = ended;
  if (ended == "aborted_safety") how = "aborted by the safety state " + state;
  if (ended == "aborted_operator") how = interrupted ? "aborted (interrupted)" : "aborted by an operator";
  if (ended == "fault_rejected") how = "not run: the simulated plant refused one of its faults";
  std::vector<std::string> failures;
  try {
    failures = record->write(out_dir, ended, how, sys::realtime_ns());
    experiment::write_folder_figure(out_dir, name);
  } catch (const std::runtime_error& e) {
    throw Failure(sys::kExitCantCreate, std::string("the run folder: ") + e.what());
  }
  if (ended == "completed") {
    std::printf("experiment %s (run %llu): completed; %llu %s in %s\n", name.c_str(),
                static_cast<unsigned long long>(run), static_cast<unsigned long long>(lines), lines_note,
                telemetry_path.c_str());
  } else {
    std::printf("experiment %s (run %llu): %s after %.2f s; %llu %s in %s\n", name.c_str(),
                static_cast<unsigned long long>(run), how.c_str(), last_t_s, static_cast<unsigned long long>(lines),
                lines_note, telemetry_path.c_str());
  }
  std::fflush(stdout);
  for (const std::string& f : failures) std::fprintf(stderr, "tankctl: run failed: %s\n", f.c_str());
  if (interrupted) return kExitInterrupted;
  return failures.empty() ? sys::kExitOk : sys::kExitRunFailed;
}

// --repeat N: N runs one after the other, each in DIR/run-K, then their
// metrics side by side with the mean and the spread in DIR/repeat.md, as
// tank-sim --repeat does. On a rig the plant is not reset between runs: each
// starts from the level the last one left. A run that fails stops the
// repeat (a safety state's cause is for an operator to see first).
int run_experiment(const Sockets& sockets, const std::string& file, std::string out_dir, unsigned repeat) {
  if (repeat <= 1) return run_once(sockets, file, out_dir);
  if (out_dir.empty()) out_dir = default_out_dir(file);
  std::vector<experiment::RunFolder> folders;
  int rc = sys::kExitOk;
  for (unsigned k = 1; k <= repeat && rc == sys::kExitOk; ++k) {
    const std::string dir = (fs::path(out_dir) / ("run-" + std::to_string(k))).string();
    rc = run_once(sockets, file, dir);
    std::error_code ec;
    if (fs::exists(fs::path(dir) / "manifest.json", ec)) folders.push_back(experiment::read_run_folder(dir));
    if (rc != sys::kExitOk && k < repeat) {
      std::fprintf(stderr, "tankctl: the repeat stops after run %u of %u: it failed\n", k, repeat);
    }
  }
  if (!folders.empty()) {
    const fs::path table_path = fs::path(out_dir) / "repeat.md";
    std::ofstream table(table_path);
    table << experiment::compare_runs(folders);
    table.close();
    if (!table) throw Failure(sys::kExitCantCreate, "cannot write " + table_path.string());
    std::printf("%zu of %u runs side by side with their mean and spread: %s\n", folders.size(), repeat,
                table_path.c_str());
  }
  return rc;
}

// tankctl experiment compare RUN...: the run folders' metrics side by side
// (rig vs twin, law vs law, a repeat's runs), on stdout.
// --figure FILE: the runs laid over each other (run_figure.hpp), the first
// run's fault windows shaded.
int compare(const std::vector<std::string>& dirs, const std::string& figure) {
  std::vector<experiment::RunFolder> folders;
  for (const std::string& d : dirs) {
    try {
      folders.push_back(experiment::read_run_folder(d));
    } catch (const std::runtime_error& e) {
      throw Failure(sys::kExitIo, e.what());
    }
  }
  try {
    const std::string table = experiment::compare_runs(folders);
    std::fwrite(table.data(), 1, table.size(), stdout);
  } catch (const std::invalid_argument& e) {
    throw Failure(sys::kExitConfig, std::string("these runs do not compare: ") + e.what());
  }
  if (!figure.empty()) {
    std::vector<experiment::RunSeries> series;
    std::vector<experiment::FigureWindow> faults;
    try {
      for (std::size_t i = 0; i < folders.size(); ++i) {
        series.push_back(experiment::read_run_series(folders[i], i == 0 ? &faults : nullptr));
      }
    } catch (const std::runtime_error& e) {
      throw Failure(sys::kExitIo, e.what());
    }
    try {
      experiment::write_run_figure(figure, folders.front().manifest.value("experiment", std::string("runs")), series,
                                   faults);
    } catch (const std::runtime_error& e) {
      throw Failure(sys::kExitCantCreate, e.what());
    }
    std::fflush(stdout);
    std::fprintf(stderr, "tankctl: %zu runs laid over each other in %s\n", series.size(), figure.c_str());
  }
  return sys::kExitOk;
}

}  // namespace

void add_experiment(CLI::App& app, Commands& out) {
  auto* experiment =
      app.add_subcommand("experiment", "Run an experiment file on tankd, abort the running one, compare runs");
  experiment->require_subcommand(1);

  auto* run = experiment->add_subcommand(
      "run", "Play FILE on tankd and record its telemetry to DIR/telemetry.ndjson until it ends");
  auto file = std::make_shared<std::string>();
  auto dir = std::make_shared<std::string>();
  run->add_option("FILE", *file, "Experiment file (config/experiments/*.json)")->required();
  run->add_option("--out-dir", *dir, "The run's folder (default: FILE's stem and the UTC start, e.g. staircase-20261221T213000Z)");
  auto repeat = std::make_shared<unsigned>(1);
  run->add_option("--repeat", *repeat,
                  "Run it N times, each in DIR/run-K, their metrics side by side in DIR/repeat.md (stops at a failed run)")
      ->check(CLI::Range(1U, 1000U));
  out.push_back({run, [file, dir, repeat](const Sockets& s) { return run_experiment(s, *file, *dir, *repeat); }});

  auto* cmp = experiment->add_subcommand(
      "compare", "Print run folders' metrics side by side, per setpoint step and fault window, with mean and spread");
  auto dirs = std::make_shared<std::vector<std::string>>();
  cmp->add_option("RUN", *dirs, "Run folders (tankctl experiment run or tank-sim --out-dir) of one experiment")
      ->required();
  auto figure = std::make_shared<std::string>();
  cmp->add_option("--figure", *figure, "Also lay the runs over each other in this SVG file (level, error, pump flow)");
  out.push_back({cmp, [dirs, figure](const Sockets&) { return compare(*dirs, *figure); }});

  auto* abort = experiment->add_subcommand("abort", "End the running experiment (setpoint and law back to the config's)");
  out.push_back({abort, [](const Sockets& s) { return print_reply(s.control, json{{"cmd", "experiment_abort"}}); }});
}

}  // namespace tank::tankctl
