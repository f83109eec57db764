#include "tank/daemon/command_stream.hpp"

#include <exception>
#include <optional>

namespace tank::daemon {

namespace {

bool blank(std::string_view line) { return line.find_first_not_of(" \t\r") == std::string_view::npos; }

}  // namespace

bool CommandStream::process(const Handler& handler, const Forward& forward, CommandStats& stats) {
  if (closing_) return false;
  bool progressed = false;
  std::size_t pos = 0;
  while (!closing_ && !awaiting_ && pending() < kMaxPendingOutputBytes && pos < in_.size()) {
    const std::size_t nl = in_.find('\n', pos);
    const std::size_t end = nl == std::string::npos ? in_.size() : nl;
    const std::size_t len = end - pos;
    if (len > kMaxLineBytes) {
      ++stats.requests;
      ++stats.errors;
      ++stats.lines_too_long;
      out_ += error_response("request line longer than " + std::to_string(kMaxLineBytes) + " bytes");
      out_ += '\n';
      closing_ = true;
      pos = in_.size();
      progressed = true;
      break;
    }
    if (nl == std::string::npos && !eof_) break;  // wait for the rest of the line
    handle_line(std::string_view(in_).substr(pos, len), handler, forward, stats);
    pos = nl == std::string::npos ? in_.size() : nl + 1;
    progressed = true;
  }
  if (closing_) {
    in_.clear();
  } else if (pos > 0) {
    in_.erase(0, pos);
  }
  return progressed;
}

void CommandStream::handle_line(std::string_view line, const Handler& handler, const Forward& forward,
                                CommandStats& stats) {
  if (blank(line)) return;
  ++stats.requests;
  CommandResult result;
  try {
    result = handler(line);
  } catch (const std::exception& e) {
    result = CommandResult{error_response(std::string("internal error: ") + e.what()), std::nullopt, false};
  } catch (...) {
    result = CommandResult{error_response("internal error"), std::nullopt, false};
  }
  if (result.rt) {
    bool queued = false;
    try {
      queued = forward(*result.rt);
    } catch (...) {
      queued = false;
    }
    if (queued) {
      ++stats.forwarded;
      if (result.await_outcome) {
        ++stats.awaited;
        awaiting_ = true;  // complete() writes the response
        return;
      }
    } else {
      ++stats.busy;
      result.ok = false;
      result.response = error_response("busy: command queue full, retry");
    }
  }
  if (!result.ok) ++stats.errors;
  out_ += result.response;
  out_ += '\n';
}

void CommandStream::complete(std::string_view response, bool ok, CommandStats& stats) {
  if (!awaiting_) return;
  awaiting_ = false;
  if (!ok) ++stats.errors;
  out_ += response;
  out_ += '\n';
}

void CommandStream::compact_output() {
  if (out_off_ == out_.size()) {
    out_.clear();
    out_off_ = 0;
  } else if (out_off_ >= kMaxPendingOutputBytes / 2) {
    out_.erase(0, out_off_);
    out_off_ = 0;
  }
}

}  // namespace tank::daemon
