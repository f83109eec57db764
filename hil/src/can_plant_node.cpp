#include "tank/hil/can_plant_node.hpp"

#include "tank/drivers/can_socket.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <utility>

#include <nlohmann/json.hpp>

namespace tank::hil {

namespace can = drivers::can;

namespace {

constexpr double kErrorFrameInterval_s = 0.1;
constexpr std::size_t kLogBufferBytes = 1U << 20;
// The foreign_id insertion carries a level this far above the true one.
constexpr double kForeignLevelOffset_m = 0.25;

std::int64_t now_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until(std::int64_t t_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000);
  // EINTR (a signal): return, the caller checks its stop flag.
  ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
}


std::uint64_t sensor_period_steps_for(const config::Config& c) {
  const double steps = 1.0 / (c.plant.sensor_rate_hz * c.sim.step_s);
  return static_cast<std::uint64_t>(std::max<long long>(1, std::llround(steps)));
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
      rng_(config.sim.seed),
      noise_(0.0, config.sim.sensor_noise_m > 0.0 ? config.sim.sensor_noise_m : 1.0),
      noise_std_m_(config.sim.sensor_noise_m),
      level_id_(config.driver.socketcan.level_sensor_id),
      command_id_(config.driver.socketcan.pump_command_id),
      step_ns_(std::max<std::int64_t>(1, static_cast<std::int64_t>(std::llround(config.sim.step_s * 1e9)))),
      sensor_period_steps_(sensor_period_steps_for(config)),
      reattach_interval_ns_(static_cast<std::int64_t>(config.driver.socketcan.reattach_interval_ms * 1e6)) {
  // foreign_id insertions: the level ID + 1, or the next one that is none of the rig's IDs.
  const auto& sc = config.driver.socketcan;
  foreign_id_ = (level_id_ + 1) & CAN_SFF_MASK;
  while (foreign_id_ == sc.level_sensor_id || foreign_id_ == sc.pump_command_id || foreign_id_ == sc.pump_status_id) {
    foreign_id_ = (foreign_id_ + 1) & CAN_SFF_MASK;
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
    std::fputs("t,x,xd,q_delivered,pump_cmd_flow,cmd_valid,pump_on,level_sent_um,bus_faults\n", log_);
  }
}

CanPlantNode::~CanPlantNode() {
  close_socket();
  if (log_ != nullptr) std::fclose(log_);
}

// --- Socket -----------------------------------------------------------------

bool CanPlantNode::open_socket(int& err) noexcept {
  // Only the PumpCommand ID, in any format, so that an extended or remote
  // frame on it is seen and counted, not used. No error frames (the node
  // sends them, it does not need to read them).
  fd_ = can::open_raw_socket({options_.interface.c_str(), {command_id_}, false, config_.driver.socketcan.rcvbuf_bytes,
                              config_.driver.socketcan.sndbuf_bytes},
                             err);
  return fd_ >= 0;
}

void CanPlantNode::close_socket() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  attached_ = false;
}

void CanPlantNode::open() {
  int err = 0;
  close_socket();
  if (!open_socket(err)) {
    throw CanUnavailable("interface " + options_.interface + ": " + std::strerror(err) +
                             (err == EAFNOSUPPORT ? " (this kernel has no CAN support)" : ""),
                         err);
  }
  // A socket binds to an interface that is down, and every send would fail
  // with ENETDOWN: at start-up that is "interface not available".
  if (!interface_up()) {
    close_socket();
    throw CanUnavailable("interface " + options_.interface + " is down", ENETDOWN);
  }
  attached_ = true;
}

bool CanPlantNode::interface_up() const {
  std::ifstream in("/sys/class/net/" + options_.interface + "/flags");
  std::string text;
  if (!(in >> text)) return true;  // no sysfs: let send() find out
  return (std::stoul(text, nullptr, 16) & IFF_UP) != 0;
}

void CanPlantNode::lost(std::int64_t now) noexcept {
  if (attached_) ++stats_.interface_lost;
  close_socket();
  next_reattach_ns_ = now + reattach_interval_ns_;
}

void CanPlantNode::maybe_reattach(std::int64_t now) noexcept {
  if (attached_ || now < next_reattach_ns_) return;
  int err = 0;
  if (open_socket(err)) {
    attached_ = true;
    ++stats_.reattaches;
  } else {
    next_reattach_ns_ = now + reattach_interval_ns_;
  }
}

bool CanPlantNode::send(std::uint32_t can_id, std::uint8_t dlc, const std::array<std::uint8_t, 8>& data,
                        std::int64_t now) noexcept {
  if (!attached_) {
    ++stats_.tx_skipped;
    return false;
  }
  can_frame k{};
  k.can_id = can_id;
  k.len = dlc;
  for (std::size_t i = 0; i < 8; ++i) k.data[i] = data[i];
  const ssize_t n = ::send(fd_, &k, sizeof k, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(sizeof k)) return true;
  const int err = n < 0 ? errno : EIO;
  if (err == ENOBUFS || err == EAGAIN || err == EWOULDBLOCK) {
    ++stats_.tx_enobufs;
    return false;
  }
  ++stats_.tx_errors;
  if (can::interface_lost(err)) lost(now);
  return false;
}

void CanPlantNode::drain_rx(std::int64_t now) noexcept {
  if (!attached_) return;
  canfd_frame k{};
  while (true) {
    const ssize_t n = ::recv(fd_, &k, sizeof k, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      if (errno == EINTR) continue;
      ++stats_.rx_errors;
      if (can::interface_lost(errno)) lost(now);
      break;
    }
    if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
      ++stats_.rx_errors;
      continue;
    }
    // Rejected frames are only counted (in cmd_rx_'s counters).
    (void)cmd_rx_.receive(can::from_kernel(k, n == static_cast<ssize_t>(CANFD_MTU)), now);
  }
}

// --- Faults -----------------------------------------------------------------

CanPlantNode::BusMask CanPlantNode::bus_faults_at(double t_s, double& overfill_m3_s) const noexcept {
  BusMask m = 0;
  overfill_m3_s = 0.0;
  for (const auto& f : scenario_.bus_faults) {
    if (!f.active_at(t_s)) continue;
    m = static_cast<BusMask>(m | bus_bit(f.type));
    if (f.type == config::BusFaultType::overfill) overfill_m3_s += f.flow_m3_s;
  }
  return m;
}

// --- Sensor -----------------------------------------------------------------

void CanPlantNode::publish(double t_s, BusMask bus, std::int64_t now) noexcept {
  using config::BusFaultType;
  using config::FaultType;
  const FaultState plant_faults = schedule_.at(t_s);
  const double noise = noise_std_m_ > 0.0 ? noise_(rng_) : 0.0;
  const double measured_m = plant_.level_m() + noise;
  const bool silent = (plant_faults.active & fault_bit(FaultType::sensor_silence)) != 0;
  // sensor_nan cannot go on the wire (a NaN is sent as 0): flagged invalid.
  const bool valid = (plant_faults.active & (fault_bit(FaultType::sensor_invalid) | fault_bit(FaultType::sensor_nan))) == 0;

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

  const can::EncodedFrame e = can::encode_level_sensor(measured_m, valid, counter, level_id_);
  can::CanFrame f = e.frame;
  std::uint8_t dlc = f.dlc;
  if ((bus & bus_bit(BusFaultType::bad_crc)) != 0) f.data[7] = static_cast<std::uint8_t>(f.data[7] ^ 0xFF);
  if ((bus & bus_bit(BusFaultType::wrong_dlc)) != 0) dlc = 7;
  const std::uint32_t level_um = (static_cast<std::uint32_t>(f.data[0]) | static_cast<std::uint32_t>(f.data[1]) << 8 |
                                  static_cast<std::uint32_t>(f.data[2]) << 16 |
                                  static_cast<std::uint32_t>(f.data[3]) << 24);

  bool sent = false;
  if (silent || (bus & (bus_bit(BusFaultType::drop) | bus_bit(BusFaultType::bus_off))) != 0) {
    ++stats_.suppressed;
  } else if (send(f.id & CAN_SFF_MASK, dlc, f.data, now)) {
    ++stats_.level_frames;
    sent = true;
  }

  if ((bus & bus_bit(BusFaultType::foreign_id)) != 0 && (bus & bus_bit(BusFaultType::bus_off)) == 0) {
    const can::EncodedFrame x = can::encode_level_sensor(plant_.level_m() + kForeignLevelOffset_m, true,
                                                         foreign_seq_.next(), foreign_id_);
    if (send(x.frame.id & CAN_SFF_MASK, x.frame.dlc, x.frame.data, now)) ++stats_.foreign_frames;
  }
  log_row(t_s, bus, sent, level_um);
}

void CanPlantNode::error_frames(double t_s, BusMask bus, std::int64_t now) noexcept {
  using config::BusFaultType;
  auto send_err = [&](std::uint32_t cls, std::uint8_t d1) {
    std::array<std::uint8_t, 8> d{};
    d[1] = d1;
    if (send(CAN_ERR_FLAG | cls, CAN_ERR_DLC, d, now)) ++stats_.error_frames;
  };
  struct Kind {
    BusFaultType type;
    std::uint32_t cls;
    std::uint8_t d1;
    double* next;
  };
  const Kind kinds[] = {
      {BusFaultType::error_passive, CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE, &next_err_passive_s_},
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
  if (sent) {
    std::fprintf(log_, "%.3f,%.9f,%.9f,%.9g,%.9g,%d,%d,%u,%s\n", t_s, plant_.level_m(), plant_.delayed_level_m(),
                 plant_.delivered_flow_m3_s(), cmd_flow_m3_s_, cmd_valid_ ? 1 : 0, pump_on_ ? 1 : 0, level_um, names);
  } else {
    std::fprintf(log_, "%.3f,%.9f,%.9f,%.9g,%.9g,%d,%d,,%s\n", t_s, plant_.level_m(), plant_.delayed_level_m(),
                 plant_.delivered_flow_m3_s(), cmd_flow_m3_s_, cmd_valid_ ? 1 : 0, pump_on_ ? 1 : 0, names);
  }
}

// --- Loop -------------------------------------------------------------------

void CanPlantNode::run(const volatile std::sig_atomic_t* stop) {
  const std::int64_t t0 = now_ns();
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
    const std::int64_t now = now_ns();
    maybe_reattach(now);
    drain_rx(now);
    const can::TimeoutStatus to = cmd_rx_.poll(now);
    const auto& last = cmd_rx_.last_value();
    cmd_valid_ = last.has_value() && !to.timed_out;
    if (cmd_valid_) had_command_ = true;
    if (to.newly && had_command_) ++stats_.pump_timeouts;
    cmd_flow_m3_s_ = last ? last->flow_m3_s() : 0.0;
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
    double t_s = static_cast<double>(k) * step_s;
    double overfill = 0.0;
    BusMask bus = bus_faults_at(t_s, overfill);
    for (; k < due; ++k) {
      t_s = static_cast<double>(k) * step_s;
      if (k >= next_sensor_step) {
        next_sensor_step += sensor_period_steps_;
        if (next_sensor_step < due) {
          ++stats_.missed_sensor_ticks;  // catching up: only the newest sample goes out
        } else {
          // The sample of plant time t_s (before this step).
          bus = bus_faults_at(t_s, overfill);
          error_frames(t_s, bus, now);
          publish(t_s, bus, now);
        }
      }
      bus = bus_faults_at(t_s, overfill);
      FaultState faults = schedule_.at(t_s);
      faults.additive_m3_s += overfill;
      plant_.step(u, faults);
      ++stats_.steps;
    }
    error_frames(static_cast<double>(k) * step_s, bus_faults_at(static_cast<double>(k) * step_s, overfill), now);
    if (end_steps != 0 && k >= end_steps) break;
    sleep_until(t0 + static_cast<std::int64_t>(k) * step_ns_);
  }
  if (log_ != nullptr) std::fflush(log_);
}

std::string CanPlantNode::summary_json() const {
  const auto& c = cmd_rx_.counters();
  nlohmann::json j;
  j["interface"] = options_.interface;
  j["start_realtime_s"] = start_realtime_s_;  // wall clock at plant time 0 (to align with candump)
  j["plant_time_s"] = plant_.time_s();
  j["final_level_m"] = plant_.level_m();
  j["frames_sent"] = {{"level_sensor", stats_.level_frames},
                      {"foreign_id", stats_.foreign_frames},
                      {"error_frames", stats_.error_frames},
                      {"total", stats_.level_frames + stats_.foreign_frames + stats_.error_frames}};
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
  j["commands"] = {{"accepted", c.accepted},    {"rejected", rejected},          {"sequence", c.sequence},
                   {"lost_frames", c.lost_frames}, {"e2e_timeouts", c.timeouts}, {"rx_errors", stats_.rx_errors}};
  j["pump_timeouts"] = stats_.pump_timeouts;
  j["loop"] = {{"steps", stats_.steps},
               {"late_wakeups", stats_.late_wakeups},
               {"max_catchup_steps", stats_.max_catchup_steps},
               {"missed_sensor_ticks", stats_.missed_sensor_ticks},
               {"interface_lost", stats_.interface_lost},
               {"reattaches", stats_.reattaches}};
  return j.dump();
}

}  // namespace tank::hil
