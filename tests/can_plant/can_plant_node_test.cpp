// tank-plant's node takes its plant from the run's config as tank-plant
// loads it (config plus scenario overrides): the pipe's dead time
// sim.input_delay_s and the plant-only model sim.plant_model, while the
// controller's model.* stays as configured. No CAN socket is opened; the
// PumpStatus tests run the node on one end of a socketpair.
#include "tank/hil/can_plant_node.hpp"

#include <gtest/gtest.h>

#include <sys/socket.h>

#include <linux/can.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/drivers/can_channel.hpp"
#include "tank/drivers/can_protocol.hpp"
#include "tank/hil/faults.hpp"
#include "tank/sys/clock.hpp"
#include "tank/sys/fd.hpp"
#include "temp_dir.hpp"

namespace tank::hil {
namespace {

constexpr const char* kConfig = R"({"driver": {"type": "socketcan"}, "model": {"outlet_area_m2": 2.0e-5}})";

CanPlantNode node_for(const config::Run& run) {
  CanPlantOptions o;
  o.interface = "vcan-test-unopened";
  return CanPlantNode(run.config, run.scenario, o);
}

TEST(CanPlantNode, PlantHonoursTheScenarioInputDelayAndPlantModel) {
  const config::Run run = config::parse_run(kConfig, "config", R"({"duration_s": 10, "overrides": {"sim": {
      "input_delay_s": 2.0, "x0_m": 0.35, "plant_model": {"outlet_area_m2": 2.2e-5, "delay_s": 1.5}}}})",
                                            "scenario");
  const CanPlantNode node = node_for(run);
  const PlantParams& p = node.plant_params();
  EXPECT_DOUBLE_EQ(p.input_delay_s, 2.0);
  EXPECT_DOUBLE_EQ(p.x0_m, 0.35);
  EXPECT_DOUBLE_EQ(p.tank.outlet_area_m2, 2.2e-5);
  EXPECT_DOUBLE_EQ(p.delay_s, 1.5);
  // The controller keeps its own model: the override is the plant's alone.
  EXPECT_DOUBLE_EQ(run.config.model.tank.outlet_area_m2, 2.0e-5);
  EXPECT_DOUBLE_EQ(run.config.model.delay_s, 2.0);
}

TEST(CanPlantNode, ShippedHilTransportScenarioGivesThePlantTwoSecondsOfDeadTime) {
  const std::string dir = std::string(TANK_SOURCE_DIR) + "/config/";
  const config::Run run = config::load_run(dir + "tankd.json", dir + "scenarios/hil-loe30-leak-transport2s.json");
  const CanPlantNode node = node_for(run);
  EXPECT_DOUBLE_EQ(node.plant_params().input_delay_s, 2.0);
  EXPECT_DOUBLE_EQ(run.config.control.input_delay_s, 2.0);  // what tankd's config must match
  EXPECT_DOUBLE_EQ(node.plant_params().tank.outlet_area_m2, run.config.model.tank.outlet_area_m2);
}

TEST(CanPlantNode, WithoutOverridesThePlantHasNoDeadTimeAndTheControllersModel) {
  const config::Run run = config::parse_run(kConfig, "config", R"({"duration_s": 10})", "scenario");
  const CanPlantNode node = node_for(run);
  EXPECT_DOUBLE_EQ(node.plant_params().input_delay_s, 0.0);
  EXPECT_DOUBLE_EQ(node.plant_params().tank.outlet_area_m2, 2.0e-5);
}

// The PumpStatus frames tank-plant sent into `peer`, decoded (LevelSensor
// frames skipped).
std::vector<drivers::can::Decoded<drivers::can::PumpStatusData>> pump_status_frames(const sys::Fd& peer) {
  std::vector<drivers::can::Decoded<drivers::can::PumpStatusData>> out;
  canfd_frame k{};
  while (::recv(peer.get(), &k, sizeof k, MSG_DONTWAIT) == static_cast<ssize_t>(CAN_MTU)) {
    const drivers::can::CanFrame f = drivers::can::from_kernel(k, false);
    if (f.id == drivers::can::kDefaultCanIds.pump_status) out.push_back(drivers::can::decode_pump_status(f));
  }
  return out;
}

// A socketpair: the node adopts `node`, `peer` stays open for what it sends.
struct SocketPair {
  SocketPair() {
    int fds[2] = {-1, -1};
    EXPECT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, fds), 0);
    node = sys::Fd(fds[0]);
    peer = sys::Fd(fds[1]);
  }
  sys::Fd node;
  sys::Fd peer;
};

struct NodeOnSocketpair {
  explicit NodeOnSocketpair(const std::string& scenario) {
    const config::Run run = config::parse_run(kConfig, "config", scenario, "scenario");
    CanPlantOptions o;
    o.interface = "fake0";
    o.duration_s = 0.06;  // sensor ticks at 0, 10, ..., 50 ms
    node.emplace(run.config, run.scenario, o);
    int fds[2] = {-1, -1};
    EXPECT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, fds), 0);
    peer = sys::Fd(fds[1]);
    node->adopt(sys::Fd(fds[0]));
    node->run(nullptr);
  }
  std::optional<CanPlantNode> node;
  sys::Fd peer;
};

TEST(CanPlantNode, SendsPumpStatusAtTheSensorRateFromThePumpModel) {
  // GIVEN a pump told nothing (0), stuck at 5e-5 m^3/s for 20 <= t < 40 ms, then alarmed
  NodeOnSocketpair n(R"({"duration_s": 1, "faults": [
      {"type": "pump_stuck", "flow_m3_s": 5e-5, "start_s": 0.02, "end_s": 0.04},
      {"type": "pump_alarm", "start_s": 0.04}]})");
  const auto frames = pump_status_frames(n.peer);
  const auto& stats = n.node->stats();
  // THEN one valid frame per sensor tick (a late tick on a loaded machine sends only the newest)
  ASSERT_EQ(frames.size() + stats.missed_sensor_ticks, 6U);
  EXPECT_EQ(stats.pump_status_frames, frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    ASSERT_EQ(frames[i].status, drivers::can::RxStatus::accepted) << i;
    if (i > 0 && stats.missed_sensor_ticks == 0) {
      EXPECT_EQ(frames[i].counter, (frames[i - 1].counter + 1) & 0x0F) << "its own rolling counter";
    }
  }
  // the first: the healthy pump told 0; the last: alarmed, delivering 0, with its fault bit; every one with the
  // pump's command timeout, plant.pump_timeout_ms (250 by default) in 10 ms units
  constexpr std::uint8_t kTimeout10ms = 25;
  for (const auto& f : frames) EXPECT_EQ(f.data.command_timeout_ms(), 250U);
  EXPECT_EQ(frames.front().data, (drivers::can::PumpStatusData{0, 0, kTimeout10ms}));
  EXPECT_EQ(frames.back().data, (drivers::can::PumpStatusData{0, kPumpFaultOvertemperature, kTimeout10ms}));
  if (stats.missed_sensor_ticks == 0) {
    EXPECT_EQ(frames[2].data, (drivers::can::PumpStatusData{50000, 0, kTimeout10ms}))
        << "stuck at 5e-5 m^3/s although told 0";
    EXPECT_EQ(frames[3].data, (drivers::can::PumpStatusData{50000, 0, kTimeout10ms}));
    EXPECT_EQ(frames[4].data.faults, kPumpFaultOvertemperature);
  }
}

TEST(CanPlantNode, SendsNoPumpStatusWhenThePumpDoesNotReport) {
  NodeOnSocketpair n(R"({"duration_s": 1, "overrides": {"plant": {"pump_reports_flow": false}}})");
  EXPECT_TRUE(pump_status_frames(n.peer).empty());
  EXPECT_EQ(n.node->stats().pump_status_frames, 0U);
  EXPECT_GT(n.node->stats().level_frames, 0U) << "the level sensor still sends";
}

TEST(CanPlantNode, ARestartedNodeResumesTheTankItsLastRunLeftAndCoastsOverTheGap) {
  // GIVEN a node that ran with a state file, stopped (its state saved), and 300 ms with no node
  const test::TempDir dir("tank-plant-node");
  const config::Run run =
      config::parse_run(kConfig, "config", R"({"duration_s": 1, "overrides": {"sim": {"x0_m": 0.4}}})", "scenario");
  CanPlantOptions o;
  o.interface = "fake0";
  o.duration_s = 0.02;
  o.state_path = dir.file("state.json");
  double saved_level_m = 0.0;
  {
    CanPlantNode first(run.config, run.scenario, o);
    EXPECT_EQ(first.coasted_s(), 0.0) << "no file: a first start at sim.x0_m";
    SocketPair sp;
    first.adopt(std::move(sp.node));
    first.run(nullptr);
    first.save_state();
    saved_level_m = first.level_m();
  }
  const std::int64_t stopped_ns = sys::monotonic_ns();
  while (sys::monotonic_ns() - stopped_ns < 300'000'000) (void)sys::sleep_until_ns(stopped_ns + 300'000'000);
  // WHEN a new node starts with the same file
  CanPlantNode second(run.config, run.scenario, o);
  EXPECT_EQ(second.level_m(), saved_level_m) << "the level the last run left";
  SocketPair sp;
  second.adopt(std::move(sp.node));
  second.run(nullptr);
  // THEN its tank drained over the time no node ran (the pump off), and its summary says so
  EXPECT_GE(second.coasted_s(), 0.3);
  EXPECT_LT(second.level_m(), saved_level_m);
  EXPECT_NE(second.summary_json().find("\"coasted_s\""), std::string::npos);
}

}  // namespace
}  // namespace tank::hil
