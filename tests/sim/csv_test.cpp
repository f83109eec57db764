// tank-sim's CSV (hil/csv.hpp): its delta_m_s column is the true lumped fault of
// the active law's model, which figures.py draws against delta_hat and reads
// |delta_on| (the causal floor of fig_tau_max_error.png) from.
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <limits>
#include <utility>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tank/config/config.hpp"
#include "tank/hil/csv.hpp"
#include "tank/hil/simulator.hpp"
#include "temp_dir.hpp"

namespace tank::hil {
namespace {

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  std::vector<std::pair<std::string, std::string>> names;  // per row: state, fault_class
  std::size_t col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) out.push_back(cell);
  return out;
}

// Runs `scenario` (config/tankd.json) in `mode` and reads back the CSV rows with from_s <= t < to_s.
Csv run_to_csv(const std::string& scenario, control::ControlMode mode, double from_s, double to_s) {
  auto run = config::load_run(TANK_SOURCE_DIR "/config/tankd.json",
                              std::filesystem::path(TANK_SOURCE_DIR "/config/scenarios/" + scenario + ".json"));
  run.config.control.mode = mode;
  const test::TempDir dir("tank-csv-test");
  const std::string path = dir.file("run.csv");
  {
    Simulator sim(run.config, run.scenario);
    CsvWriter csv(path, control::TankModel(run.config.model.tank));
    sim.run([&](const SimSample& s) { csv.write(s); });
    csv.close();
  }
  std::ifstream in(path);
  Csv out;
  std::string line;
  std::getline(in, line);
  out.header = split(line);
  while (std::getline(in, line)) {
    const auto cells = split(line);
    const double t = std::stod(cells.at(0));
    if (t < from_s || t >= to_s) continue;
    std::vector<double> row;
    // The name columns (state, fault_class) as NaN: every other cell is a number.
    for (const auto& c : cells) {
      const bool name = !c.empty() && std::isalpha(static_cast<unsigned char>(c[0])) != 0 && c != "nan" && c != "inf";
      row.push_back(name ? std::numeric_limits<double>::quiet_NaN() : std::stod(c));
    }
    out.rows.push_back(row);
    out.names.push_back({cells.at(out.col("state")), cells.at(out.col("fault_class"))});
  }
  return out;
}

TEST(SimCsv, HeaderIsTheDocumentedOne) {
  const Csv csv = run_to_csv("fault-free", control::ControlMode::nominal, 0.0, 0.01);
  EXPECT_EQ(csv.header, split(CsvWriter::kHeader));
  EXPECT_EQ(csv.header, split("t_s,level_m,level_delayed_m,setpoint_m,u_nom_m3_s,u_add_m3_s,u_m3_s,q_m3_s,alpha,v_m2,"
                              "vdot_m2_s,prediction_m,delta_hat_m_s,fault_detected,xdot_m_s,delta_m_s,pump_reported_m3_s,"
                              "flow_m3_s,state,fault_class,residual_pump_m3_s,residual_mass_m_s,residual_jump_m,"
                              "twin_level_m"));
  // The names are the tables' (a fault-free run: running, no class).
  EXPECT_EQ(csv.names.back().first, "running");
  EXPECT_EQ(csv.names.back().second, "none");
  ASSERT_FALSE(csv.rows.empty());
  EXPECT_EQ(csv.rows[0].size(), csv.header.size());
}

TEST(SimCsv, PumpReportedIsTheDeliveredFlowOfAHealthyPumpWithoutNoise) {
  // GIVEN the fault-free run without flow noise and without a pipe
  const Csv csv = run_to_csv("fault-free", control::ControlMode::nominal, 1.0, 2.0);
  ASSERT_FALSE(csv.rows.empty());
  // THEN the pump reports what it delivers (q(t - 0) = q)
  for (const auto& r : csv.rows) EXPECT_DOUBLE_EQ(r[csv.col("pump_reported_m3_s")], r[csv.col("q_m3_s")]);
}

TEST(SimCsv, DeltaIsZeroWithoutAFaultOnTheControllersOwnModel) {
  // GIVEN the fault-free run (plant model = controller model, no pipe)
  const Csv csv = run_to_csv("fault-free", control::ControlMode::active_ftc, 0.0, 150.0);
  const std::size_t delta = csv.col("delta_m_s");
  double worst = 0.0;
  for (const auto& r : csv.rows) worst = std::max(worst, std::fabs(r[delta]));
  // THEN the true lumped fault is 0 up to the CSV's 9 significant digits (rates up to ~0.02 m/s)
  EXPECT_LT(worst, 1e-9);
}

TEST(SimCsv, DeltaAtTheOnsetOfLoe30LeakIsTheFaultsLevelRate) {
  // GIVEN loe30-leak under the active law, settled at the 0.4 m setpoint when the fault starts at 80 s
  const Csv csv = run_to_csv("loe30-leak", control::ControlMode::active_ftc, 79.9985, 80.0005);
  ASSERT_EQ(csv.rows.size(), 2U);
  const auto& before = csv.rows[0];
  const auto& onset = csv.rows[1];
  EXPECT_LT(std::fabs(before[csv.col("delta_m_s")]), 1e-9);
  // THEN delta = (alpha - 1) g(xd) q - alpha S_o2 sqrt(2 g0 x) / S, computed here from the same row
  // (eq. 40: the leak inside alpha, on the current level; the inlet gain on x(t - d)).
  const double x = onset[csv.col("level_m")];
  const double xd = onset[csv.col("level_delayed_m")];
  const double q = onset[csv.col("q_m3_s")];
  const double alpha = 0.7;
  const double area_m2 = 0.0154;
  const double g = (1.0 + 0.68 - 0.6614 * xd + 0.7857 * xd * xd) / area_m2;
  const double expected = (alpha - 1.0) * g * q - alpha * 1.0e-5 * std::sqrt(2.0 * 9.81 * x) / area_m2;
  EXPECT_DOUBLE_EQ(onset[csv.col("alpha")], alpha);
  EXPECT_NEAR(onset[csv.col("delta_m_s")], expected, 1e-8);
  // AND it is the 2.37 mm/s |delta_on| of the causal floor |delta_on| tau
  // (docs/control.md#measured)
  EXPECT_NEAR(onset[csv.col("delta_m_s")], -2.365e-3, 0.005e-3);
  // AND xdot - delta is the model's rate f(xd) + g(xd) q
  const double f = -2.0e-5 * std::sqrt(2.0 * 9.81 * xd) / area_m2;
  EXPECT_NEAR(onset[csv.col("xdot_m_s")] - onset[csv.col("delta_m_s")], f + g * q, 1e-8);
}

}  // namespace
}  // namespace tank::hil
