// The runs' figures: a run folder's traces read back from what either runner
// wrote (tankctl's telemetry lines of the experiment, tank-sim's samples.csv)
// with its fault windows, and drawn to an SVG: one run, or several laid over
// each other; what cannot be read or drawn is named.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "slurp.hpp"
#include "tank/experiment/run_figure.hpp"
#include "temp_dir.hpp"

namespace tank::experiment {
namespace {

using tank::test::slurp;

using ::testing::HasSubstr;

// The SVG's text, its hex character references decoded (PLplot writes every
// character of a label as &#xNN;).
std::string svg_text(const std::string& svg) {
  std::string out;
  const std::regex ref("&#x([0-9a-fA-F]+);");
  for (std::sregex_iterator it(svg.begin(), svg.end(), ref), end; it != end; ++it) {
    out.push_back(static_cast<char>(std::stoi((*it)[1].str(), nullptr, 16)));
  }
  return out;
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

const char* kManifest = R"({"experiment": "loe", "law": "active_ftc", "runner": "tankd", "driver": "sim",
  "duration_s": 4, "faults": [{"index": 0, "type": "leak", "start_s": 1, "end_s": 2},
                              {"index": 1, "type": "sensor_bias", "start_s": 3, "end_s": null}]})";

// The folder as read_run_folder gives it, with the manifest above.
RunFolder folder_at(const std::filesystem::path& dir) {
  return RunFolder{.dir = dir, .manifest = nlohmann::json::parse(kManifest), .metrics = nlohmann::json::object()};
}

TEST(RunFigure, ATankctlFoldersTraceIsItsExperimentsLinesAndItsFaultWindowsTheManifests) {
  const test::TempDir dir("figure");
  std::string lines;
  // Before the experiment, its 4 s, its end: only the active lines count.
  lines += R"({"level_m": 0.1, "setpoint_m": 0.4, "flow_m3_s": 0, "experiment": {"active": false, "t_s": null}})" "\n";
  for (int k = 0; k < 40; ++k) {
    nlohmann::json l = {{"level_m", k == 5 ? nlohmann::json(nullptr) : nlohmann::json(0.2 + 0.001 * k)},
                        {"setpoint_m", 0.3}, {"flow_m3_s", 1e-5},
                        {"experiment", {{"active", true}, {"t_s", 0.1 * k}}}};
    lines += l.dump() + "\n";
  }
  lines += R"({"level_m": 0.3, "setpoint_m": 0.4, "flow_m3_s": 0, "experiment": {"active": false, "t_s": null}})" "\n";
  dir.write("telemetry.ndjson", lines);
  std::vector<FigureWindow> faults;
  const RunSeries s = read_run_series(folder_at(dir.path()), &faults);
  ASSERT_EQ(s.t_s.size(), 40U);
  EXPECT_TRUE(std::isnan(s.level_m[5])) << "a line without a usable level stays a gap";
  EXPECT_DOUBLE_EQ(s.level_m[6], 0.206);
  EXPECT_EQ(s.label, "loe active_ftc (tankd, sim)");
  ASSERT_EQ(faults.size(), 2U);
  EXPECT_EQ(faults[0].label, "faults[0] leak");
  EXPECT_DOUBLE_EQ(faults[0].to_s, 2.0);
  EXPECT_DOUBLE_EQ(faults[1].to_s, 4.0) << "a fault without an end lasts to the run's";
}

TEST(RunFigure, ATankSimFoldersTraceIsItsSamplesByColumnName) {
  const test::TempDir dir("figure");
  dir.write("samples.csv", "t_s,level_m,setpoint_m,u_m3_s,flow_m3_s\n0,0.1,0.4,9,1e-4\n0.01,0.11,0.4,9,2e-4\n");
  const RunSeries s = read_run_series(folder_at(dir.path()));
  ASSERT_EQ(s.t_s.size(), 2U);
  EXPECT_DOUBLE_EQ(s.level_m[1], 0.11);
  EXPECT_DOUBLE_EQ(s.flow_m3_s[1], 2e-4) << "by name, not by position";
}

TEST(RunFigure, OneRunIsDrawnAndSeveralAreLaidOverEachOtherWithTheirNames) {
  const test::TempDir dir("figure");
  RunSeries a;
  a.label = "loe active_ftc (tankd, sim)";
  for (int k = 0; k < 5000; ++k) {
    a.t_s.push_back(0.01 * k);
    a.level_m.push_back(0.4 * (1.0 - std::exp(-0.01 * k / 5.0)));
    a.setpoint_m.push_back(0.4);
    a.flow_m3_s.push_back(1e-4);
  }
  RunSeries b = a;
  b.label = "loe active_ftc (tank-sim, twin)";
  const std::vector<FigureWindow> faults{{.from_s = 10, .to_s = 20, .label = "faults[0] leak"}};
  write_run_figure(dir.path() / "one.svg", "the fill", std::span(&a, 1), faults);
  const std::vector<RunSeries> both{a, b};
  write_run_figure(dir.path() / "two.svg", "rig and twin", both, faults);
  const std::string one = slurp(dir.path() / "one.svg");
  const std::string two = slurp(dir.path() / "two.svg");
  ASSERT_THAT(one, HasSubstr("<svg"));
  EXPECT_THAT(svg_text(one), HasSubstr("the fill"));
  EXPECT_THAT(svg_text(one), HasSubstr("faults[0] leak"));
  EXPECT_THAT(svg_text(two), HasSubstr("1: loe active_ftc (tankd, sim)"));
  EXPECT_THAT(svg_text(two), HasSubstr("2: loe active_ftc (tank-sim, twin)"));
  // Three panels of traces per run: the second run adds its three.
  EXPECT_GT(count(two, "<polyline"), count(one, "<polyline"));
  // The traces are thinned: 5000 samples do not make 5000 points.
  EXPECT_LT(one.size(), 2'000'000U);
}

TEST(RunFigure, WhatCannotBeReadOrDrawnIsNamed) {
  const test::TempDir dir("figure");
  try {
    (void)read_run_series(folder_at(dir.path()));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("neither telemetry.ndjson nor samples.csv"));
  }
  dir.write("samples.csv", "t_s,level_m\n0,0.1\n");
  try {
    (void)read_run_series(folder_at(dir.path()));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("samples.csv: no column setpoint_m"));
  }
  RunSeries empty;
  empty.label = "x";
  EXPECT_THROW(write_run_figure(dir.path() / "e.svg", "t", std::span(&empty, 1), {}), std::runtime_error);
  RunSeries one{.label = "x", .t_s = {0.0, 1.0}, .level_m = {0.1, 0.2}, .setpoint_m = {0.2, 0.2}, .flow_m3_s = {0, 0}};
  try {
    write_run_figure(dir.path() / "no" / "such" / "dir.svg", "t", std::span(&one, 1), {});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("dir.svg: cannot write"));
  }
}

}  // namespace
}  // namespace tank::experiment
