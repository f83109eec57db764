// What the telemetry line's tests share: a typical sample, its timing, the
// parse of one line.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "tank/config/fault_table.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "temp_dir.hpp"

namespace tank::test::telemetry_line {


using nlohmann::json;
using tank::control::ControlMode;
using tank::control::ControlStatus;
using tank::control::SafetyState;
using tank::ipc::encode_telemetry_line;
using tank::ipc::TelemetrySample;
using tank::ipc::TimingSummary;
using tank::test::TempDir;
using tank::drivers::DriverStatus;
using FaultType = tank::config::FaultType;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline tank::drivers::FaultMask bit(FaultType t) { return static_cast<tank::drivers::FaultMask>(1U << static_cast<unsigned>(t)); }

inline TelemetrySample typical_sample(std::uint64_t cycle = 1234) {
  TelemetrySample s;
  s.cycle = cycle;
  s.t_ns = 12'340'000'000 + static_cast<std::int64_t>(cycle) * 10'000'000;
  s.wall_ns = 1'700'000'000'123'456'789;
  s.state = SafetyState::running;
  s.mode = ControlMode::ftc;
  s.law_status = ControlStatus::ok;
  s.rt = true;
  s.level_m = 0.3987 + 1e-4 * std::sin(static_cast<double>(cycle));
  s.level_delayed_m = 0.3981;
  s.setpoint_m = 0.4;
  s.u_nom_m3_s = 1.21e-4;
  s.u_add_m3_s = 3.4e-6;
  s.u_m3_s = 1.244e-4;
  s.flow_m3_s = 1.244e-4;
  s.v_m2 = 8.45e-7;
  s.vdot_m2_s = -1.2e-8;
  s.sensor_age_ms = 3.5;
  s.plant_faults = 0;
  s.read_status = DriverStatus::ok;
  s.write_status = DriverStatus::ok;
  s.latency_ns = 42'000;
  s.compute_ns = 7'500;
  s.overruns = 2;
  s.driver = {cycle, cycle, 1, 2, 3, 4};
  s.bus.rx_bound_hits = 17;
  s.bus.rx_overflows = 250;
  s.bus.babbling = true;
  s.bus.babble_events = 2;
  s.bus.sensor_frames_hz = 9100.0;
  return s;
}

inline const TimingSummary kTiming{21.5, 80.25, 140.0, 12.0};

inline json parse_line(const std::string& line) {
  EXPECT_FALSE(line.empty());
  EXPECT_EQ(line.back(), '\n') << "a line ends in a newline";
  EXPECT_EQ(line.find('\n'), line.size() - 1) << "exactly one newline, at the end";
  return json::parse(line);
}

// ---------------------------------------------------------------- encoding

}  // namespace tank::test::telemetry_line
