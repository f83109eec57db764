// A driver without a plant, for the RT loop's tests (the rig's path: no
// FaultInjector, so an experiment's faults are emulated): every read is a
// fresh sample of the level the test sets, it records the pump command it was
// last sent, and it reports the bus counters the test sets.
#pragma once

#include <cstdint>
#include <string_view>

#include "tank/drivers/driver.hpp"

namespace tank::test {

class FixedLevelDriver final : public drivers::Driver {
 public:
  std::string_view name() const noexcept override { return "fixed-level"; }
  void configure() override {}
  void activate(std::int64_t) override {}
  void deactivate(std::int64_t) noexcept override {}
  drivers::DriverStatus read(std::int64_t now_ns, drivers::LevelSample& out) noexcept override {
    out.level_m = level_m;
    out.valid = valid;
    out.stamp_ns = now_ns;
    out.sequence = ++sequence_;
    return drivers::DriverStatus::ok;
  }
  drivers::DriverStatus write(std::int64_t, const drivers::PumpCommand& cmd) noexcept override {
    sent = cmd;
    ++writes;
    return drivers::DriverStatus::ok;
  }
  drivers::DriverCounters counters() const noexcept override { return {}; }
  drivers::BusCounters bus_counters() const noexcept override { return bus; }

  double level_m{0.38};
  bool valid{true};
  drivers::BusCounters bus{};
  drivers::PumpCommand sent{};  // the last command written
  std::uint64_t writes{0};

 private:
  std::uint32_t sequence_{0};
};

}  // namespace tank::test
