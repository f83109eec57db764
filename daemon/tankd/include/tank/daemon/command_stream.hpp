// One connection of the command socket without the socket: the framing of
// requests into lines, their handling, and the queue of response lines.
// CommandServer owns one per client and does the I/O around it (recv into
// receive(), send from pending_output()); the fuzz tests drive the same code
// with partial reads of every size.
//
// Framing: one request per '\n'-terminated line; blank lines are ignored; a
// line longer than kMaxLineBytes gets an error response and the stream is
// closing (the rest of the input is discarded). After receive_eof() a final
// line without '\n' is handled too. Lines are handled only while less than
// kMaxPendingOutputBytes of responses are waiting (backpressure), and not
// while a request waits for the RT loop's outcome (CommandResult's
// await_outcome: acknowledge), so that the responses stay in request order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/rt_types.hpp"

namespace tank::daemon {

struct CommandStats {
  std::uint64_t accepted{0};       // connections admitted
  std::uint64_t refused{0};        // peers not authorized
  std::uint64_t rejected_full{0};  // connections over kMaxClients, the per-user cap or the reserve
  std::uint64_t idle_closed{0};    // clients closed for idling (CommandServer::kIdleTimeoutNs)
  std::uint64_t requests{0};       // non-empty lines handled (incl. over-long ones)
  std::uint64_t errors{0};         // error responses (incl. busy and over-long lines)
  std::uint64_t forwarded{0};      // RtCommands accepted by forward()
  std::uint64_t awaited{0};        // of those, requests answered with the RT loop's outcome (complete())
  std::uint64_t busy{0};           // RtCommands refused by forward() (ring full)
  std::uint64_t lines_too_long{0};
  std::uint64_t read_pauses{0};    // times a client's reading was paused for backpressure
  std::uint64_t accept_errors{0};  // accept4 failures other than EAGAIN (e.g. EMFILE)
};

class CommandStream {
 public:
  using Handler = std::function<CommandResult(std::string_view line)>;
  // Returns false when the RT ring is full (nothing was queued).
  using Forward = std::function<bool(const RtCommand&)>;

  static constexpr std::size_t kMaxLineBytes = 4096;
  static constexpr std::size_t kMaxPendingOutputBytes = 64 * 1024;

  // Bytes as they came from one read (any size, any split).
  void receive(std::string_view bytes) { in_.append(bytes); }
  // The peer shut down writing.
  void receive_eof() noexcept { eof_ = true; }

  // Handles complete lines while the output is below its bound: each goes to
  // `handler`; a result's RtCommand goes to `forward`, and when that returns
  // false (or throws) the response is a "busy" error instead. Returns whether
  // any input was consumed. Counts requests, errors, forwarded, busy and
  // lines_too_long in `stats`.
  bool process(const Handler& handler, const Forward& forward, CommandStats& stats);

  // A request waits for the RT loop's outcome: no further line is handled
  // until complete() gives its response.
  bool awaiting() const noexcept { return awaiting_; }
  // The awaited request's response (one JSON object, no newline); `ok` false
  // counts it as an error in `stats`. Ignored when nothing is awaited.
  void complete(std::string_view response, bool ok, CommandStats& stats);

  // Responses not yet sent; consume_output(n) after n of them were sent.
  std::string_view pending_output() const noexcept { return std::string_view(out_).substr(out_off_); }
  std::size_t pending() const noexcept { return out_.size() - out_off_; }
  void consume_output(std::size_t n) noexcept { out_off_ += n; }
  // Frees the sent part of the output buffer (after a round of sending).
  void compact_output();

  bool eof() const noexcept { return eof_; }
  // An over-long line was answered: close once the output is sent.
  bool closing() const noexcept { return closing_; }
  // Nothing more can come: close once the output is sent.
  bool done() const noexcept { return closing_ || (eof_ && in_.empty() && !awaiting_); }
  std::size_t buffered_input() const noexcept { return in_.size(); }

 private:
  void handle_line(std::string_view line, const Handler& handler, const Forward& forward, CommandStats& stats);

  std::string in_;          // received bytes not yet handled
  std::string out_;         // queued responses
  std::size_t out_off_{0};  // bytes of `out_` already sent
  bool eof_{false};         // peer shut down writing
  bool closing_{false};     // close once `out_` is sent (over-long line)
  bool awaiting_{false};    // a request waits for the RT loop's outcome
};

}  // namespace tank::daemon
