// tank-plant's node takes its plant from the run's config as tank-plant
// loads it (config plus scenario overrides): the pipe's dead time
// sim.input_delay_s and the plant-only model sim.plant_model, while the
// controller's model.* stays as configured. No CAN socket is opened.
#include "tank/hil/can_plant_node.hpp"

#include <gtest/gtest.h>

#include <string>

#include "tank/config/config.hpp"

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

}  // namespace
}  // namespace tank::hil
