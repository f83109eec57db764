// The command protocol as the control socket sees it: a byte stream arriving
// in reads of fuzzer-chosen sizes (as systemd's fuzz-varlink does), through
// CommandStream (framing, backpressure) and handle_command, with a reader
// that drains the responses at a fuzzer-chosen pace.
//
// Input: byte 0 flags (bit 0 sim driver, bit 1 test hooks, bit 2 the status
// callback throws, bits 3-5 how many response bytes the peer reads per round:
// 0 = all, n = 64 << n); byte 1 which forward() calls find the RT ring full
// (call i is refused when bit i % 8 is set); byte 2 the number k (mod 17) of
// read sizes that follow; k bytes of read sizes (each + 1, used in turn); the
// rest is the stream. k = 0: the whole stream in one read.
//
// An acknowledge awaits the RT loop's outcome: the harness gives one at once,
// released and not by turns.
//
// Checks: the responses and every forwarded RtCommand are exactly those of
// the same stream delivered in one read (framing does not depend on how the
// bytes were split); one response line per request, each a JSON object with
// a boolean "ok" and, when false, a non-empty "error"; errors counted as
// such; every forwarded command valid and allowed in its context; input and
// output buffers bounded.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "fuzz_targets.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/command_stream.hpp"

namespace tank::fuzz {

namespace {

using daemon::CommandStream;
using daemon::RtCommand;
using nlohmann::json;

constexpr std::size_t kHeaderBytes = 3;
constexpr std::size_t kMaxReadSizes = 16;
// The longest single response (the status object is the largest): the output
// may exceed kMaxPendingOutputBytes by at most one response.
constexpr std::size_t kMaxResponseBytes = 8192;

struct Setup {
  bool sim_driver{false};
  bool test_hooks{false};
  bool status_throws{false};
  std::size_t read_per_round{0};  // 0: everything
  std::uint8_t busy_mask{0};
};

struct Transcript {
  std::string output;
  std::vector<std::string> forwarded;  // each RtCommand, described
  daemon::CommandStats stats{};
  std::size_t forward_calls{0};
};

std::string describe(const RtCommand& c) {
  json j;
  j["type"] = static_cast<int>(c.type);
  switch (c.type) {
    case RtCommand::Type::set_setpoint: j["setpoint_m"] = c.setpoint_m; break;
    case RtCommand::Type::set_mode: j["mode"] = static_cast<int>(c.mode); break;
    case RtCommand::Type::inject_fault:
      j["fault"] = {static_cast<int>(c.fault.type),
                    c.fault.start_s,
                    std::isinf(c.fault.end_s) ? -1.0 : c.fault.end_s,
                    c.fault.alpha,
                    c.fault.area_m2,
                    c.fault.amplitude_m3_s,
                    c.fault.period_s};
      break;
    case RtCommand::Type::stall_loop: j["stall_ns"] = c.stall_ns; break;
    case RtCommand::Type::clear_faults:
    case RtCommand::Type::acknowledge:
    case RtCommand::Type::set_params: break;
  }
  return j.dump();
}

void check_rt_command(const RtCommand& c, const Setup& s, const config::Config& cfg) {
  switch (c.type) {
    case RtCommand::Type::set_setpoint:
      FUZZ_CHECK(std::isfinite(c.setpoint_m) && c.setpoint_m >= cfg.commands.setpoint_min_m &&
                     c.setpoint_m <= cfg.commands.setpoint_max_m,
                 "setpoint forwarded outside the limits: " + describe(c));
      break;
    case RtCommand::Type::set_mode:
      FUZZ_CHECK(c.mode == control::ControlMode::nominal || c.mode == control::ControlMode::ftc ||
                     c.mode == control::ControlMode::active_ftc,
                 describe(c));
      break;
    case RtCommand::Type::inject_fault:
      FUZZ_CHECK(s.sim_driver, "inject_fault forwarded without the sim driver");
      FUZZ_CHECK(static_cast<std::size_t>(c.fault.type) < config::kFaultTypeCount, describe(c));
      FUZZ_CHECK(std::isfinite(c.fault.start_s) && c.fault.start_s >= 0.0 && c.fault.end_s > c.fault.start_s,
                 "fault window: " + describe(c));
      FUZZ_CHECK(c.fault.alpha > 0.0 && c.fault.alpha <= 1.0, "alpha: " + describe(c));
      FUZZ_CHECK(std::isfinite(c.fault.area_m2) && c.fault.area_m2 >= 0.0, "area: " + describe(c));
      FUZZ_CHECK(c.fault.amplitude_m3_s >= -1.0 && c.fault.amplitude_m3_s <= 1.0, "amplitude: " + describe(c));
      FUZZ_CHECK(std::isfinite(c.fault.period_s) && c.fault.period_s >= 0.0, "period: " + describe(c));
      break;
    case RtCommand::Type::clear_faults:
      FUZZ_CHECK(s.sim_driver, "clear_faults forwarded without the sim driver");
      break;
    case RtCommand::Type::stall_loop:
      FUZZ_CHECK(s.test_hooks, "stall_loop forwarded without loop.test_hooks");
      FUZZ_CHECK(c.stall_ns > 0 && c.stall_ns <= 60'000'000'000LL, "stall_ns: " + describe(c));
      break;
    case RtCommand::Type::acknowledge: break;  // allowed everywhere
    case RtCommand::Type::set_params: FUZZ_CHECK(false, "set_params is not a socket command"); break;
  }
}

// Runs `stream` through CommandStream in reads of `sizes` (cycled; empty =
// one read), the way CommandServer::service() alternates sending and handling.
Transcript run(std::string_view stream, const std::vector<std::size_t>& sizes, const Setup& s) {
  static const config::Config cfg{};
  daemon::CommandContext ctx;
  ctx.config = &cfg;
  ctx.sim_driver = s.sim_driver;
  ctx.test_hooks = s.test_hooks;
  ctx.status = [&s]() -> json {
    if (s.status_throws) throw std::runtime_error("status unavailable");
    return json{{"cycle", 42}, {"state", "running"}};
  };

  Transcript t;
  const CommandStream::Handler handler = [&ctx](std::string_view line) { return daemon::handle_command(line, ctx); };
  const CommandStream::Forward forward = [&](const RtCommand& c) {
    const bool full = ((s.busy_mask >> (t.forward_calls++ % 8)) & 1U) != 0;
    check_rt_command(c, s, cfg);
    if (full) return false;
    t.forwarded.push_back(describe(c));
    return true;
  };

  CommandStream cs;
  auto send = [&] {  // the peer reads up to read_per_round bytes
    std::string_view out = cs.pending_output();
    if (s.read_per_round != 0) out = out.substr(0, s.read_per_round);
    t.output.append(out);
    cs.consume_output(out.size());
    cs.compact_output();
  };
  auto service = [&] {
    for (;;) {
      send();
      bool progressed = cs.process(handler, forward, t.stats);
      if (cs.awaiting()) {
        // The RT loop's outcome, as the daemon gives it: released or not, by turns.
        daemon::AcknowledgeOutcome o;
        o.released = t.stats.awaited % 2 == 1;
        o.released_state = control::SafetyState::sensor_jump;
        const daemon::CommandResult answer = daemon::acknowledge_response(o);
        cs.complete(answer.response, answer.ok, t.stats);
        progressed = true;
      }
      FUZZ_CHECK(cs.pending() <= CommandStream::kMaxPendingOutputBytes + kMaxResponseBytes,
                 "output buffer beyond its bound: " + std::to_string(cs.pending()));
      if (!progressed) {
        if (cs.pending() < CommandStream::kMaxPendingOutputBytes) {
          // Stopped for want of input: what is left is one partial line.
          FUZZ_CHECK(cs.buffered_input() <= CommandStream::kMaxLineBytes,
                     "input buffer holds " + std::to_string(cs.buffered_input()) + " bytes after handling");
        }
        if (cs.pending() == 0) return;
      }
    }
  };

  std::size_t i = 0;
  while (!stream.empty() && !cs.closing()) {
    const std::size_t n = sizes.empty() ? stream.size() : std::min(sizes[i++ % sizes.size()], stream.size());
    cs.receive(stream.substr(0, n));
    stream.remove_prefix(n);
    service();
  }
  cs.receive_eof();
  service();
  FUZZ_CHECK(cs.done(), "input left unhandled after end-of-file: " + std::to_string(cs.buffered_input()) + " bytes");
  return t;
}

void check_responses(const Transcript& t) {
  std::size_t lines = 0;
  std::size_t errors = 0;
  std::size_t pos = 0;
  FUZZ_CHECK(t.output.empty() || t.output.back() == '\n', "output does not end with a newline");
  while (pos < t.output.size()) {
    const std::size_t nl = t.output.find('\n', pos);
    const std::string_view line = std::string_view(t.output).substr(pos, nl - pos);
    pos = nl + 1;
    ++lines;
    const json r = json::parse(line.begin(), line.end(), nullptr, false);
    FUZZ_CHECK(r.is_object(), "response is not a JSON object: " + std::string(line));
    FUZZ_CHECK(r.contains("ok") && r["ok"].is_boolean(), "response without a boolean ok: " + std::string(line));
    if (!r["ok"].get<bool>()) {
      ++errors;
      FUZZ_CHECK(r.contains("error") && r["error"].is_string() && !r["error"].get<std::string>().empty(),
                 "error response without a message: " + std::string(line));
    }
  }
  FUZZ_CHECK(lines == t.stats.requests,
             std::to_string(lines) + " responses to " + std::to_string(t.stats.requests) + " requests");
  FUZZ_CHECK(errors == t.stats.errors,
             std::to_string(errors) + " error responses, " + std::to_string(t.stats.errors) + " counted");
  FUZZ_CHECK(t.forwarded.size() == t.stats.forwarded, "forwarded count");
  FUZZ_CHECK(t.stats.forwarded + t.stats.busy == t.forward_calls, "forward calls");
  FUZZ_CHECK(t.stats.lines_too_long <= 1, "more than one over-long line handled on one connection");
}

}  // namespace

int command_one_input(const std::uint8_t* data, std::size_t size) {
  if (size < kHeaderBytes) return 0;
  Setup s;
  s.sim_driver = (data[0] & 0x01) != 0;
  s.test_hooks = (data[0] & 0x02) != 0;
  s.status_throws = (data[0] & 0x04) != 0;
  const unsigned pace = (data[0] >> 3) & 0x07;
  s.read_per_round = pace == 0 ? 0 : std::size_t{64} << pace;
  s.busy_mask = data[1];
  const std::size_t k = std::min<std::size_t>(data[2] % (kMaxReadSizes + 1), size - kHeaderBytes);
  std::vector<std::size_t> sizes;
  for (std::size_t i = 0; i < k; ++i) sizes.push_back(std::size_t{data[kHeaderBytes + i]} + 1);
  const std::string_view stream(reinterpret_cast<const char*>(data) + kHeaderBytes + k, size - kHeaderBytes - k);

  const Transcript split = run(stream, sizes, s);
  check_responses(split);
  if (!sizes.empty()) {
    const Transcript whole = run(stream, {}, s);
    FUZZ_CHECK(split.output == whole.output, "responses depend on how the input was split into reads");
    FUZZ_CHECK(split.forwarded == whole.forwarded, "forwarded commands depend on how the input was split");
  }
  return 0;
}

}  // namespace tank::fuzz
