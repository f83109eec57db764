#include "last_gasp.hpp"

#include <signal.h>

#include <atomic>

namespace tank::daemon::last_gasp {

namespace {

std::atomic<drivers::Driver*> g_driver{nullptr};
static_assert(std::atomic<drivers::Driver*>::is_always_lock_free, "read from a signal handler");

constexpr int kFatalSignals[] = {SIGABRT, SIGSEGV, SIGBUS, SIGILL, SIGFPE};

extern "C" void on_fatal_signal(int sig) {
  if (drivers::Driver* d = g_driver.load(std::memory_order_acquire)) d->emergency_stop();
  // SA_RESETHAND restored the default action; the signal is blocked while
  // this handler runs, so it is delivered (and ends tankd) on return. A
  // fault (SIGSEGV, ...) raises itself again by re-executing.
  ::raise(sig);
}

}  // namespace

bool install() noexcept {
  struct sigaction sa{};
  sa.sa_handler = on_fatal_signal;
  sa.sa_flags = SA_RESETHAND;
  sigemptyset(&sa.sa_mask);
  for (const int sig : kFatalSignals) {
    if (::sigaction(sig, &sa, nullptr) != 0) return false;
  }
  return true;
}

void arm(drivers::Driver* driver) noexcept { g_driver.store(driver, std::memory_order_release); }

}  // namespace tank::daemon::last_gasp
