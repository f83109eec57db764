// tank-plant's state file: the water of a tank across a restart of its node.
#include "tank/hil/plant_state_file.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "temp_dir.hpp"

namespace tank::hil {
namespace {

PlantParams params(double step_s = 0.001) {
  PlantParams p;
  p.x0_m = 0.3;
  p.delay_s = 2.0;
  p.input_delay_s = 0.5;
  p.step_s = step_s;
  return p;
}

std::string error_of(const std::string& path, const PlantParams& p) {
  try {
    (void)read_plant_state(path, p);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(PlantStateFile, IsReadBackAsItWasWritten) {
  const test::TempDir dir("tank-plant-state");
  Plant plant(params());
  for (int k = 0; k < 3000; ++k) plant.step(k < 2000 ? 1.4e-4 : 0.0, FaultState{});
  const SavedPlant s = saved_now(plant);
  write_plant_state(dir.file("state.json"), s);
  const auto back = read_plant_state(dir.file("state.json"), params());
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->state.level_history_m, s.state.level_history_m);
  EXPECT_EQ(back->state.pipe_history_m3_s, s.state.pipe_history_m3_s);
  EXPECT_EQ(back->end_monotonic_ns, s.end_monotonic_ns);
  EXPECT_EQ(back->boot_id, s.boot_id);
  EXPECT_FALSE(std::filesystem::exists(dir.file("state.json.tmp"))) << "the temporary file is renamed over it";
}

TEST(PlantStateFile, NoFileIsAFirstStart) {
  const test::TempDir dir("tank-plant-state");
  EXPECT_FALSE(read_plant_state(dir.file("none.json"), params()).has_value());
}

TEST(PlantStateFile, AnotherPlantsOrAnotherBootsStateIsRefusedByName) {
  const test::TempDir dir("tank-plant-state");
  const Plant plant(params());
  SavedPlant s = saved_now(plant);
  write_plant_state(dir.file("state.json"), s);
  EXPECT_NE(error_of(dir.file("state.json"), params(0.002)).find("step_s is 0.001, this plant's is 0.002"),
            std::string::npos);
  PlantParams longer = params();
  longer.input_delay_s = 1.0;
  EXPECT_NE(error_of(dir.file("state.json"), longer).find("input_delay_s"), std::string::npos);
  s.boot_id = "00000000-0000-0000-0000-000000000000";
  write_plant_state(dir.file("old.json"), s);
  EXPECT_NE(error_of(dir.file("old.json"), params()).find("written in another boot"), std::string::npos);
}

TEST(PlantStateFile, AFileThatIsNotAStateIsNamedWithWhatIsWrong) {
  const test::TempDir dir("tank-plant-state");
  dir.write("junk.json", "{\"format\": \"tank-plant state 1\"");
  EXPECT_NE(error_of(dir.file("junk.json"), params()).find("junk.json: not JSON"), std::string::npos);
  dir.write("other.json", R"({"format": "something else"})");
  EXPECT_NE(error_of(dir.file("other.json"), params()).find("expected \"tank-plant state 1\""), std::string::npos);
  dir.write("short.json", R"({"format": "tank-plant state 1", "step_s": 0.001})");
  EXPECT_NE(error_of(dir.file("short.json"), params()).find("delay_s"), std::string::npos);
}

TEST(PlantStateFile, AFileThatCannotBeWrittenIsAnErrorNamingIt) {
  const Plant plant(params());
  try {
    write_plant_state("/nonexistent-dir/state.json", saved_now(plant));
    FAIL() << "written where no folder is";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/state.json"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tank::hil
