#include "tank/hil/can_plant_node.hpp"

#include <linux/can.h>
#include <linux/can/error.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include <nlohmann/json.hpp>

#include "tank/config/can_bus.hpp"
#include "tank/sys/clock.hpp"

namespace tank::hil {

namespace can = drivers::can;

namespace {

constexpr double kErrorFrameInterval_s = 0.1;
constexpr std::size_t kLogBufferBytes = 1U << 20;
// The foreign_id insertion carries a level this far above the true one.
constexpr double kForeignLevelOffset_m = 0.25;

std::uint64_t sensor_period_steps_for(const config::Config& c) {
  const double steps = 1.0 / (c.plant.sensor_rate_hz * c.sim.step_s);
  return static_cast<std::uint64_t>(std::max<long long>(1, std::llround(steps)));
}

// Only the PumpCommand ID, in any format, so that an extended or remote frame
// on it is seen and counted, not used. No error frames (the node sends them,
// it does not need to read them).
can::ChannelOptions channel_options(const config::Config& c, const std::string& interface) {
  can::ChannelOptions o;
  o.interface = interface;
  o.receive({c.driver.socketcan.pump_command_id});
  o.error_frames = false;
  o.rcvbuf_bytes = c.driver.socketcan.rcvbuf_bytes;
  o.sndbuf_bytes = c.driver.socketcan.sndbuf_bytes;
  o.reattach_interval_ns = static_cast<std::int64_t>(c.driver.socketcan.reattach_interval_ms * 1e6);
  return o;
}

}  // namespace

CanPlantNode::CanPlantNode(const config::Config& config, const config::Scenario& scenario, CanPlantOptions options)
    : config_(config),
      scenario_(scenario),
      options_(std::move(options)),
      plant_(plant_params_from(config)),
      schedule_(scenario.faults),
      cmd_rx_(config.driver.socketcan.pump_command_id,
              std::max<std::int64_t>(1, static_cast<std::int64_t>(std::llround(config.plant.pump_timeout_ms * 1e6)))),
      sensor_(sensor_params_from(config)),
      pump_(pump_params_from(config)),
      status_id_(config.driver.socketcan.pump_status_id),
      // Rounded up: the pump never reports a shorter timeout than it keeps.
      pump_timeout_10ms_(static_cast<std::uint8_t>(std::clamp(
          std::ceil(config.plant.pump_timeout_ms / static_cast<double>(can::kPumpTimeoutUnitMs)), 1.0, 255.0))),
      channel_(channel_options(config, options_.interface)),
      level_id_(config.driver.socketcan.level_sensor_id),
      command_id_(config.driver.socketcan.pump_command_id),
      step_ns_(std::max<std::int64_t>(1, static_cast<std::int64_t>(std::llround(config.sim.step_s * 1e9)))),
      sensor_period_steps_(sensor_period_steps_for(config)),
      rx_bound_per_tick_(config::derived_rx_bound(config.sim.step_s, config.driver.socketcan.bitrate_bps)) {
  // foreign_id insertions: the level ID + 1, or the next one that is none of the rig's IDs.
  const auto& sc = config.driver.socketcan;
  foreign_id_ = (level_id_ + 1) & CAN_SFF_MASK;
  while (foreign_id_ == sc.level_sensor_id || foreign_id_ == sc.pump_command_id || foreign_id_ == sc.pump_status_id) {
    foreign_id_ = (foreign_id_ + 1) & CAN_SFF_MASK;
  }
  if (!options_.state_path.empty()) {
    resumed_ = read_plant_state(options_.state_path, plant_.params());
    if (resumed_) {
      try {
        plant_.resume(resumed_->state);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("state file " + options_.state_path + ": " + e.what());
      }
    }
  }
  if (scenario.bus_faults.size() > config::kMaxFaults) {
    throw std::invalid_argument("bus_faults: at most " + std::to_string(config::kMaxFaults) + " entries");
  }
  if (!options_.log_path.empty()) {
    log_ = std::fopen(options_.log_path.c_str(), "w");
    if (log_ == nullptr) {
      throw std::runtime_error("cannot create log file " + options_.log_path + ": " + std::strerror(errno));
    }
    std::setvbuf(log_, nullptr, _IOFBF, kLogBufferBytes);
    std::fputs(
        "t,x,xd,q_delivered,pump_cmd_flow,cmd_valid,pump_on,level_sent_um,bus_faults,"
        "cmd_age_ms,late_ms\n",
        log_);
  }
}

CanPlantNode::~CanPlantNode() {
  if (log_ != nullptr) std::fclose(log_);
}

// --- Channel ----------------------------------------------------------------

void CanPlantNode::open() {
  int err = 0;
  if (!channel_.open(err)) {
    throw CanUnavailable("interface " + options_.interface + ": " + std::strerror(err) +
                             (err == EAFNOSUPPORT ? " (this kernel has no CAN support)" : ""),
                         err);
  }
  // A socket binds to an interface that is down, and every send would fail
  // with ENETDOWN: at start-up that is "interface not available".
  if (!channel_.interface_up()) {
    channel_.close();
    throw CanUnavailable("interface " + options_.interface + " is down", ENETDOWN);
  }
}

bool CanPlantNode::send(const can::CanFrame& f, std::int64_t now) noexcept {
  switch (channel_.send(f, now)) {
    case can::SendStatus::sent: return true;
    case can::SendStatus::queue_full: ++stats_.tx_enobufs; return false;
    case can::SendStatus::error:
    case can::SendStatus::lost: ++stats_.tx_errors; return false;
    case can::SendStatus::detached: ++stats_.tx_skipped; return false;
  }
  return false;
}

void CanPlantNode::drain_rx(std::int64_t now) noexcept {
  // Rejected frames are only counted (in cmd_rx_'s counters). Bounded like
  // tankd's drain, per tick of sim.step_s: a flood on the PumpCommand ID must
  // not stop the sensor frames and the pump timeout; the rest waits.
  const can::DrainResult r =
      channel_.drain(now, rx_bound_per_tick_, [&](const can::CanFrame& f) { (void)cmd_rx_.receive(f, now); });
  if (r.bound_hit) ++stats_.rx_bound_hits;
}

// --- Faults -----------------------------------------------------------------

CanPlantNode::BusMask CanPlantNode::bus_faults_at(double t_s) const noexcept {
  BusMask m = 0;
  for (const auto& f : scenario_.bus_faults) {
    if (f.active_at(t_s)) m = static_cast<BusMask>(m | bus_bit(f.type));
  }
  return m;
}

// --- Sensor -----------------------------------------------------------------

void CanPlantNode::publish(double t_s, BusMask bus, std::int64_t now) noexcept {
  using config::BusFaultType;
  using config::FaultType;
  const SensorReading reading = sensor_.sample(plant_.level_m(), schedule_.at(t_s));
  const bool silent = !reading.present;
  // sensor_nan cannot go on the wire (a NaN is sent as 0): flagged invalid.
  const bool valid = reading.valid && !reading.not_a_number;

  // The counter. A frame lost on the bus (drop, bus_off) still used its counter.
  std::uint8_t counter = 0;
  if ((bus & bus_bit(BusFaultType::repeat_counter)) != 0 && have_level_counter_) {
    counter = last_level_counter_;
  } else if ((bus & bus_bit(BusFaultType::skip_counter)) != 0) {
    (void)level_seq_.next();
    counter = level_seq_.next();
  } else {
    counter = level_seq_.next();
  }
  last_level_counter_ = counter;
  have_level_counter_ = true;

  // The value on the wire, quantised to 1 um as the sensor sends it.
  const std::uint32_t level_um = can::level_m_to_um(reading.level_m).value;
  can::CanFrame f = can::encode(can::LevelSensorData{level_um, valid}, counter, level_id_);
  if ((bus & bus_bit(BusFaultType::bad_crc)) != 0) f.data[7] = static_cast<std::uint8_t>(f.data[7] ^ 0xFF);
  if ((bus & bus_bit(BusFaultType::wrong_dlc)) != 0) f.dlc = 7;

  bool sent = false;
  if (silent || (bus & (bus_bit(BusFaultType::drop) | bus_bit(BusFaultType::bus_off))) != 0) {
    ++stats_.suppressed;
  } else if (send(f, now)) {
    ++stats_.level_frames;
    sent = true;
  }

  if ((bus & bus_bit(BusFaultType::foreign_id)) != 0 && (bus & bus_bit(BusFaultType::bus_off)) == 0) {
    const can::EncodedFrame x =
        can::encode_level_sensor(plant_.level_m() + kForeignLevelOffset_m, true, foreign_seq_.next(), foreign_id_);
    if (send(x.frame, now)) ++stats_.foreign_frames;
  }
  log_row(t_s, bus, sent, level_um);
}

// --- Pump -------------------------------------------------------------------

void CanPlantNode::publish_pump_status(double t_s, double u_m3_s, BusMask bus, std::int64_t now) noexcept {
  if (!pump_.reports()) return;
  // What the pump delivers at the level's sample instant: told u (clamped
  // as Plant::step clamps it), under the faults of t_s.
  const double q_cmd_m3_s = std::isfinite(u_m3_s) ? std::clamp(u_m3_s, 0.0, plant_.params().pump_max_m3_s) : 0.0;
  const PumpReport r = pump_.report(q_cmd_m3_s, schedule_.at(t_s));
  // A frame lost to bus-off still used its counter, as LevelSensor's does.
  const std::uint8_t counter = status_seq_.next();
  if ((bus & bus_bit(config::BusFaultType::bus_off)) != 0) return;
  const can::EncodedFrame f = can::encode_pump_status(r.reported_m3_s, r.fault_bits, counter, status_id_, pump_timeout_10ms_);
  if (send(f.frame, now)) ++stats_.pump_status_frames;
}

void CanPlantNode::error_frames(double t_s, BusMask bus, std::int64_t now) noexcept {
  using config::BusFaultType;
  auto send_err = [&](std::uint32_t cls, std::uint8_t d1) {
    can::CanFrame e;
    e.error = true;
    e.id = cls;
    e.dlc = CAN_ERR_DLC;
    e.data[1] = d1;
    if (send(e, now)) ++stats_.error_frames;
  };
  struct Kind {
    BusFaultType type;
    std::uint32_t cls;
    std::uint8_t d1;
    double* next;
  };
  const Kind kinds[] = {
      {BusFaultType::error_passive, CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE,
       &next_err_passive_s_},
      {BusFaultType::bus_off, CAN_ERR_BUSOFF, 0, &next_bus_off_s_},
  };
  for (const Kind& kind : kinds) {
    const bool active = (bus & bus_bit(kind.type)) != 0;
    const bool was = (prev_bus_ & bus_bit(kind.type)) != 0;
    if (active && (!was || t_s >= *kind.next)) {
      send_err(kind.cls, kind.d1);
      *kind.next = (was ? *kind.next : t_s) + kErrorFrameInterval_s;
      if (*kind.next <= t_s) *kind.next = t_s + kErrorFrameInterval_s;  // after a long stall
    } else if (!active && was) {
      send_err(CAN_ERR_RESTARTED, 0);
    }
  }
  prev_bus_ = bus;
}

void CanPlantNode::log_row(double t_s, BusMask bus, bool sent, std::uint32_t level_um) noexcept {
  if (log_ == nullptr) return;
  char names[160];
  std::size_t len = 0;
  names[0] = '\0';
  for (std::size_t i = 0; i < config::kBusFaultTypeCount; ++i) {
    const auto t = static_cast<config::BusFaultType>(i);
    if ((bus & bus_bit(t)) == 0) continue;
    const int n = std::snprintf(names + len, sizeof names - len, "%s%s", len == 0 ? "" : "|", config::to_string(t));
    if (n < 0 || static_cast<std::size_t>(n) >= sizeof names - len) break;
    len += static_cast<std::size_t>(n);
  }
  // cmd_age_ms: the newest valid PumpCommand's age when this tick decided pump_on (empty before the first);
  // late_ms: how long after the row's plant time the tick ran (the loop's lateness, which the pump's
  // timeout is subject to in wall time).
  char age[32] = "";
  if (cmd_age_ms_ >= 0.0) std::snprintf(age, sizeof age, "%.3f", cmd_age_ms_);
  const double late_ms = 1e-6 * static_cast<double>(tick_ns_ - t0_ns_) - 1e3 * t_s;
  if (sent) {
    std::fprintf(log_, "%.3f,%.9f,%.9f,%.9g,%.9g,%d,%d,%u,%s,%s,%.3f\n", t_s, plant_.level_m(),
                 plant_.delayed_level_m(), plant_.delivered_flow_m3_s(), cmd_flow_m3_s_, cmd_valid_ ? 1 : 0,
                 pump_on_ ? 1 : 0, level_um, names, age, late_ms);
  } else {
    std::fprintf(log_, "%.3f,%.9f,%.9f,%.9g,%.9g,%d,%d,,%s,%s,%.3f\n", t_s, plant_.level_m(), plant_.delayed_level_m(),
                 plant_.delivered_flow_m3_s(), cmd_flow_m3_s_, cmd_valid_ ? 1 : 0, pump_on_ ? 1 : 0, names, age,
                 late_ms);
  }
}

// --- Loop -------------------------------------------------------------------

void CanPlantNode::run(const volatile std::sig_atomic_t* stop) {
  std::int64_t t0 = sys::monotonic_ns();
  if (resumed_) {
    // The water went on while no node ran; plant time 0 is after the coast.
    coasted_s_ = std::max(0.0, 1e-9 * static_cast<double>(t0 - resumed_->end_monotonic_ns));
    plant_.coast(coasted_s_);
    t0 = sys::monotonic_ns();
  }
  t0_ns_ = t0;
  timespec rt{};
  ::clock_gettime(CLOCK_REALTIME, &rt);
  start_realtime_s_ = static_cast<double>(rt.tv_sec) + 1e-9 * static_cast<double>(rt.tv_nsec);
  cmd_rx_.reset(t0);
  const double step_s = config_.sim.step_s;
  const std::uint64_t end_steps =
      options_.duration_s > 0.0 ? static_cast<std::uint64_t>(std::llround(options_.duration_s / step_s)) : 0;
  std::uint64_t k = 0;                 // plant steps done; plant time = k * step_s
  std::uint64_t next_sensor_step = 0;  // the first frame goes out at t = 0
  while (stop == nullptr || *stop == 0) {
    const std::int64_t now = sys::monotonic_ns();
    tick_ns_ = now;
    (void)channel_.maybe_reattach(now);
    drain_rx(now);
    const can::TimeoutStatus to = cmd_rx_.poll(now);
    const auto& last = cmd_rx_.last_value();
    cmd_valid_ = last.has_value() && !to.timed_out;
    if (cmd_valid_) had_command_ = true;
    if (to.newly && had_command_) ++stats_.pump_timeouts;
    cmd_flow_m3_s_ = last ? last->flow_m3_s() : 0.0;
    cmd_age_ms_ = last ? 1e-6 * static_cast<double>(to.age_ns) : -1.0;
    pump_on_ = cmd_valid_ && last->enable && !last->safe_state;
    const double u = pump_on_ ? cmd_flow_m3_s_ : 0.0;

    // The steps due by now (at least the one for this tick).
    std::uint64_t due = static_cast<std::uint64_t>((now - t0) / step_ns_);
    if (due <= k) due = k + 1;
    if (end_steps != 0) due = std::min(due, end_steps);
    const std::uint64_t n_steps = due - k;
    if (n_steps > 1) {
      ++stats_.late_wakeups;
      stats_.max_catchup_steps = std::max(stats_.max_catchup_steps, n_steps);
    }
    for (; k < due; ++k) {
      const double t_s = static_cast<double>(k) * step_s;
      if (k >= next_sensor_step) {
        next_sensor_step += sensor_period_steps_;
        if (next_sensor_step < due) {
          ++stats_.missed_sensor_ticks;  // catching up: only the newest sample goes out
        } else {
          // The sample of plant time t_s (before this step).
          const BusMask bus = bus_faults_at(t_s);
          error_frames(t_s, bus, now);
          publish(t_s, bus, now);
          publish_pump_status(t_s, u, bus, now);
        }
      }
      plant_.step(u, schedule_.at(t_s));
      ++stats_.steps;
    }
    error_frames(static_cast<double>(k) * step_s, bus_faults_at(static_cast<double>(k) * step_s), now);
    if (end_steps != 0 && k >= end_steps) break;
    // EINTR (a signal): the loop checks its stop flag.
    (void)sys::sleep_until_ns(t0 + static_cast<std::int64_t>(k) * step_ns_);
  }
  if (log_ != nullptr) std::fflush(log_);
}

void CanPlantNode::save_state() const {
  if (!options_.state_path.empty()) write_plant_state(options_.state_path, saved_now(plant_));
}

std::string CanPlantNode::summary_json() const {
  const auto& c = cmd_rx_.counters();
  nlohmann::json j;
  j["interface"] = options_.interface;
  j["start_realtime_s"] = start_realtime_s_;  // wall clock at plant time 0 (to align with candump)
  j["start_monotonic_s"] = 1e-9 * static_cast<double>(t0_ns_);  // CLOCK_MONOTONIC at plant time 0 (telemetry's t_s)
  j["plant_time_s"] = plant_.time_s();
  j["final_level_m"] = plant_.level_m();
  if (resumed_) j["resumed"] = {{"state_file", options_.state_path}, {"coasted_s", coasted_s_}};
  j["frames_sent"] = {
      {"level_sensor", stats_.level_frames},
      {"pump_status", stats_.pump_status_frames},
      {"foreign_id", stats_.foreign_frames},
      {"error_frames", stats_.error_frames},
      {"total", stats_.level_frames + stats_.pump_status_frames + stats_.foreign_frames + stats_.error_frames}};
  j["tx"] = {{"enobufs", stats_.tx_enobufs},
             {"errors", stats_.tx_errors},
             {"skipped_interface_lost", stats_.tx_skipped},
             {"suppressed_by_faults", stats_.suppressed}};
  nlohmann::json rejected;
  rejected["crc"] = c.crc;
  rejected["dlc"] = c.dlc;
  rejected["reserved"] = c.reserved;
  rejected["repetition"] = c.repetition;
  rejected["foreign_id"] = c.foreign_id;
  rejected["extended_id"] = c.extended_id;
  rejected["rtr"] = c.rtr;
  rejected["fd"] = c.fd;
  rejected["error_frames"] = c.error_frames;
  rejected["total"] = c.rejected();
  j["commands"] = {{"accepted", c.accepted},     {"rejected", rejected},
                   {"sequence", c.sequence},     {"lost_frames", c.lost_frames},
                   {"e2e_timeouts", c.timeouts}, {"rx_errors", channel_.counters().rx_errors}};
  j["pump_timeouts"] = stats_.pump_timeouts;
  j["loop"] = {{"steps", stats_.steps},
               {"late_wakeups", stats_.late_wakeups},
               {"max_catchup_steps", stats_.max_catchup_steps},
               {"missed_sensor_ticks", stats_.missed_sensor_ticks},
               {"rx_bound_per_tick", rx_bound_per_tick_},
               {"rx_bound_hits", stats_.rx_bound_hits},
               {"rx_overflows", channel_.counters().rx_overflows},
               {"interface_lost", channel_.counters().lost},
               {"reattaches", channel_.counters().reattaches}};
  return j.dump();
}

}  // namespace tank::hil
