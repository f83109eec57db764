// The signals tankd acts on, read from a signalfd in the I/O thread's epoll:
// SIGTERM and SIGINT stop it, SIGHUP reloads the configuration. SIGPIPE is
// blocked too: a client that hangs up is an EPIPE from send(), not a signal.
#pragma once

#include <signal.h>

#include <functional>

#include "tank/sys/fd.hpp"

namespace tank::daemon {

class SignalFd {
 public:
  enum class Request { stop, reload };

  SignalFd();

  // Blocks the signals in the calling thread. Called before any other thread
  // exists, so that the RT thread inherits the mask and is never interrupted
  // by them. False (errno set) when pthread_sigmask fails.
  bool block();
  // Opens the signalfd for them (non-blocking); false (errno set) on failure.
  bool open();
  int fd() const noexcept { return fd_.get(); }

  // Reads every pending signal and calls `on` for each, with its name.
  void drain(const std::function<void(Request, const char* signal_name)>& on);

 private:
  sigset_t mask_;
  sys::Fd fd_;
};

}  // namespace tank::daemon
