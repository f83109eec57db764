#include "signals.hpp"

#include <pthread.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

namespace tank::daemon {

SignalFd::SignalFd() {
  sigemptyset(&mask_);
  sigaddset(&mask_, SIGTERM);
  sigaddset(&mask_, SIGINT);
  sigaddset(&mask_, SIGHUP);
  sigaddset(&mask_, SIGPIPE);
}

bool SignalFd::block() { return ::pthread_sigmask(SIG_BLOCK, &mask_, nullptr) == 0; }

bool SignalFd::open() {
  fd_ = sys::Fd(::signalfd(-1, &mask_, SFD_NONBLOCK | SFD_CLOEXEC));
  return static_cast<bool>(fd_);
}

void SignalFd::drain(const std::function<void(Request, const char*)>& on) {
  signalfd_siginfo si{};
  while (::read(fd_.get(), &si, sizeof si) == static_cast<ssize_t>(sizeof si)) {
    switch (si.ssi_signo) {
      case SIGTERM:
      case SIGINT: {
        const char* name = si.ssi_signo == SIGTERM ? "SIGTERM" : "SIGINT";
        spdlog::info("{}: stopping (the pump gets flow 0)", name);
        on(Request::stop, name);
        break;
      }
      case SIGHUP: on(Request::reload, "SIGHUP"); break;
      default: break;
    }
  }
}

}  // namespace tank::daemon
