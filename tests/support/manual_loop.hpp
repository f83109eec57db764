// The RT loop run one cycle at a time at its period, on a simulated clock
// (no thread, no sleeping), over a driver of the test's choice: the harness of
// the loop's cycle-by-cycle tests.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/daemon/rt_loop.hpp"
#include "tank/daemon/spsc_ring.hpp"

namespace tank::test {

template <class Driver>
struct ManualLoop {
  // `args` construct the driver; it is configured and activated here.
  template <class... Args>
  explicit ManualLoop(const config::Config& c, Args&&... args)
      : config(c),
        driver(std::forward<Args>(args)...),
        loop(c, driver, daemon::LoopChannels{telemetry, commands, events}) {
    driver.configure();
    driver.activate(now);
  }
  // One cycle; the last telemetry sample it published.
  daemon::TelemetrySample cycle() {
    now += loop.period_ns();
    loop.run_cycle(now, now);
    daemon::TelemetrySample s;
    daemon::TelemetrySample last;
    while (telemetry.pop(s)) last = s;
    return last;
  }
  // The events so far (only those of `type`, when given).
  std::vector<daemon::LoopEvent> take_events() {
    std::vector<daemon::LoopEvent> out;
    daemon::LoopEvent e;
    while (events.pop(e)) out.push_back(e);
    return out;
  }
  std::vector<daemon::LoopEvent> take_events(daemon::LoopEvent::Type type) {
    std::vector<daemon::LoopEvent> out;
    for (const daemon::LoopEvent& e : take_events()) {
      if (e.type == type) out.push_back(e);
    }
    return out;
  }
  // Hands `plan` to the loop as the daemon does (claim, fill, publish);
  // returns its run number, 0 when the slot was not free.
  std::uint64_t start(const daemon::ExperimentPlan& plan) {
    daemon::ExperimentPlan* slot = loop.experiment_slot().claim();
    if (slot == nullptr) return 0;
    const std::uint64_t run = slot->run;
    *slot = plan;
    slot->run = run;
    loop.experiment_slot().publish();
    return run;
  }

  config::Config config;
  daemon::SpscRing<daemon::TelemetrySample> telemetry{1 << 16};
  daemon::SpscRing<daemon::RtCommand> commands{256};
  daemon::SpscRing<daemon::LoopEvent> events{1 << 14};
  Driver driver;
  daemon::RtLoop loop;
  std::int64_t now{1'000'000'000};
};

}  // namespace tank::test
