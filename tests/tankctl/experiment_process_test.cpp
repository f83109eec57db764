// tankctl experiment run and abort against a tankd on the sim driver (its
// sockets in a temporary directory): a short experiment completes and its
// telemetry is in DIR/telemetry.ndjson; a file with problems is refused with
// each named and exit 78; Ctrl-C aborts it (exit 130); abort ends one from
// another client and is refused when none runs.
#include <signal.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tankd_process.hpp"

namespace {

using namespace tank::process_test;

fs::path write_experiment(const fs::path& dir, const std::string& name, const json& e) {
  const fs::path p = dir / (name + ".json");
  std::ofstream(p) << e.dump(2);
  return p;
}

std::vector<json> read_lines(const fs::path& p) {
  std::vector<json> out;
  std::ifstream in(p);
  for (std::string l; std::getline(in, l);) {
    EXPECT_TRUE(json::accept(l)) << l;
    if (json::accept(l)) out.push_back(json::parse(l));
  }
  return out;
}

// The setpoint tankd's status reports, once the loop has published a sample
// (status takes it from the newest one; null before the first).
json status_setpoint(const Daemon& dm) {
  json sp;
  for (int i = 0; i < 500 && !sp.is_number(); ++i) {
    sp = request(dm.control(), {{"cmd", "status"}})["status"]["setpoint_m"];
    if (!sp.is_number()) std::this_thread::sleep_for(10ms);
  }
  return sp;
}

std::map<std::string, std::string> env_of(const Daemon& dm) {
  return {{"TANKD_RUNTIME_DIR", (dm.dir.path() / "run").string()}};
}

TEST(TankctlExperiment, RunCompletesAShortExperimentAndRecordsItsTelemetry) {
  Daemon dm;
  const fs::path file = write_experiment(dm.dir.path(), "steps", {{"duration_s", 1.5},
      {"setpoint", {{{"at_s", 0}, {"m", 0.3}}, {{"at_s", 0.75}, {"m", 0.35}}}},
      {"mode", {{{"at_s", 0.5}, {"law", "nominal"}}}},
      {"faults", {{{"type", "loss_of_effectiveness"}, {"alpha", 0.7}, {"start_s", 0.25}}}}});
  const fs::path out_dir = dm.dir.path() / "run-1";
  Process p = Process::spawn({TANKCTL_BINARY, "experiment", "run", file.string(), "--out-dir", out_dir.string()},
                             dm.dir.path(), env_of(dm));
  ASSERT_EQ(p.wait(20000ms), 0) << p.stderr_text() << p.stdout_text();
  EXPECT_NE(p.stdout_text().find("experiment steps (run 1): completed; "), std::string::npos) << p.stdout_text();

  const std::vector<json> lines = read_lines(out_dir / "telemetry.ndjson");
  ASSERT_GE(lines.size(), 10U);
  // Every line is the experiment's; the last says how it ended.
  for (const json& l : lines) EXPECT_EQ(l["experiment"]["run"], 1) << l.dump();
  EXPECT_EQ(lines.back()["experiment"]["active"], false);
  EXPECT_EQ(lines.back()["experiment"]["ended"], "completed");
  bool saw_step = false;
  bool saw_nominal = false;
  bool saw_loe = false;
  for (const json& l : lines) {
    if (!l["experiment"]["active"].get<bool>()) continue;
    const double t = l["experiment"]["t_s"].get<double>();
    if (t >= 0.76) {
      EXPECT_DOUBLE_EQ(l["setpoint_m"].get<double>(), 0.35);
      saw_step = true;
    }
    if (t >= 0.51 && l["mode"] == "nominal") saw_nominal = true;
    for (const auto& f : l["faults"]) saw_loe = saw_loe || f == "loss_of_effectiveness";
  }
  EXPECT_TRUE(saw_step);
  EXPECT_TRUE(saw_nominal);
  EXPECT_TRUE(saw_loe) << "the sim plant plays the fault";
  // After it: the config's setpoint again, and the plant's fault cleared.
  EXPECT_EQ(status_setpoint(dm), 0.4);

  // The run folder, as the twin's: the evidence of the fault, the running
  // configuration and the file it played.
  std::ifstream manifest_file(out_dir / "manifest.json");
  ASSERT_TRUE(manifest_file) << "no manifest.json";
  const json manifest = json::parse(manifest_file);
  EXPECT_EQ(manifest["result"], "passed") << manifest.dump(2);
  EXPECT_EQ(manifest["runner"], "tankd");
  EXPECT_EQ(manifest["driver"], "sim");
  EXPECT_EQ(manifest["faults"][0]["took_effect"], true);
  EXPECT_GE(manifest["faults"][0]["first_t_s"].get<double>(), 0.25);
  EXPECT_TRUE(fs::exists(out_dir / "experiment" / "steps.json"));
  EXPECT_TRUE(fs::exists(out_dir / manifest["config"]["copy"].get<std::string>()));
  std::ifstream metrics_file(out_dir / "metrics.json");
  ASSERT_TRUE(metrics_file) << "no metrics.json";
  EXPECT_EQ(json::parse(metrics_file)["setpoint_steps"].size(), 2U);
  EXPECT_GT(fs::file_size(out_dir / "figure.svg"), 0U);
}

TEST(TankctlExperiment, ASafetyStateAbortsTheExperimentAndRunExitsOne) {
  Daemon dm;
  // The sim plant's sensor goes silent 0.3 s in: the safety state sensor_timeout.
  const fs::path file = write_experiment(dm.dir.path(), "silence", {{"duration_s", 30},
      {"setpoint", {{{"at_s", 0}, {"m", 0.3}}}},
      {"faults", {{{"type", "sensor_silence"}, {"start_s", 0.3}}}}});
  const fs::path out_dir = dm.dir.path() / "silence-run";
  Process p = Process::spawn({TANKCTL_BINARY, "experiment", "run", file.string(), "--out-dir", out_dir.string()},
                             dm.dir.path(), env_of(dm));
  ASSERT_EQ(p.wait(20000ms), 1) << p.stderr_text() << p.stdout_text();
  EXPECT_NE(p.stdout_text().find("experiment silence (run 1): aborted by the safety state sensor_timeout after "),
            std::string::npos)
      << p.stdout_text();
  const std::vector<json> lines = read_lines(out_dir / "telemetry.ndjson");
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back()["experiment"]["ended"], "aborted_safety");
  EXPECT_EQ(lines.back()["state"], "sensor_timeout");
  // The folder is written all the same, its run failed, saying how.
  EXPECT_NE(p.stderr_text().find("tankctl: run failed: the experiment did not complete: aborted by the safety state "
                                 "sensor_timeout"),
            std::string::npos)
      << p.stderr_text();
  std::ifstream manifest_file(out_dir / "manifest.json");
  ASSERT_TRUE(manifest_file) << "no manifest.json";
  EXPECT_EQ(json::parse(manifest_file)["result"], "failed");
}

TEST(TankctlExperiment, AFileWithProblemsIsRefusedWithEachNamedAndExit78) {
  Daemon dm;
  const fs::path file = write_experiment(dm.dir.path(), "bad", {{"duration_s", 10},
      {"overrides", {{"sim", {{"input_delay_s", 2}}}}},
      {"setpoint", {{{"at_s", 0}, {"m", 0.9}}}}});
  Process p = Process::spawn({TANKCTL_BINARY, "experiment", "run", file.string(), "--out-dir",
                              (dm.dir.path() / "out").string()},
                             dm.dir.path(), env_of(dm));
  EXPECT_EQ(p.wait(), 78);
  const std::string err = p.stderr_text();
  EXPECT_NE(err.find("experiment rejected"), std::string::npos) << err;
  EXPECT_NE(err.find("  overrides must be empty for tankd"), std::string::npos) << err;
  EXPECT_NE(err.find("  setpoint[0].m must be in"), std::string::npos) << err;
  EXPECT_EQ(status_setpoint(dm), 0.4) << "nothing started";
  EXPECT_FALSE(fs::exists(dm.dir.path() / "out")) << "no run folder is left behind";
}

TEST(TankctlExperiment, CtrlCAbortsTheExperimentFirstAndExits130) {
  Daemon dm;
  const fs::path file = write_experiment(dm.dir.path(), "long", {{"duration_s", 600},
      {"setpoint", {{{"at_s", 0}, {"m", 0.3}}}}});
  const fs::path out_dir = dm.dir.path() / "long-run";
  Process p = Process::spawn({TANKCTL_BINARY, "experiment", "run", file.string(), "--out-dir", out_dir.string()},
                             dm.dir.path(), env_of(dm));
  // Wait until the experiment plays (its setpoint reaches the status).
  bool playing = false;
  for (int i = 0; i < 200 && !playing; ++i) {
    std::this_thread::sleep_for(25ms);
    playing = request(dm.control(), {{"cmd", "status"}})["status"]["setpoint_m"] == 0.3;
  }
  ASSERT_TRUE(playing);
  // A second start is refused, naming the running one.
  Process second = Process::spawn({TANKCTL_BINARY, "experiment", "run", file.string(), "--out-dir",
                                   (dm.dir.path() / "second").string()},
                                  dm.dir.path(), env_of(dm));
  EXPECT_EQ(second.wait(), 1);
  EXPECT_NE(second.stderr_text().find("an experiment is already running: \"long\" (run 1)"), std::string::npos)
      << second.stderr_text();
  // And so is what would change the run under it: a setpoint, a reload
  // (its record names the configuration it started with), a fault of the
  // operator's.
  Process sp = Process::spawn({TANKCTL_BINARY, "setpoint", "0.35"}, dm.dir.path(), env_of(dm));
  EXPECT_EQ(sp.wait(), 1);
  const json reload = request(dm.control(), {{"cmd", "reload"}});
  EXPECT_EQ(reload["ok"], false) << reload.dump();
  ASSERT_TRUE(reload["problems"].is_array()) << reload.dump();
  EXPECT_NE(reload["problems"][0].get<std::string>().find("a reload is refused while the experiment \"long\" runs"),
            std::string::npos)
      << reload.dump();
  const json inject = request(dm.control(), {{"cmd", "inject_fault"},
                                             {"fault", {{"type", "leak"}, {"area_m2", 1e-6}}}});
  EXPECT_EQ(inject["ok"], false) << inject.dump();
  EXPECT_NE(inject.dump().find("inject_fault is refused while the experiment"), std::string::npos) << inject.dump();

  p.kill(SIGINT);
  EXPECT_EQ(p.wait(), 130) << p.stderr_text() << p.stdout_text();
  EXPECT_NE(p.stdout_text().find("aborted (interrupted)"), std::string::npos) << p.stdout_text();
  const std::vector<json> lines = read_lines(out_dir / "telemetry.ndjson");
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back()["experiment"]["ended"], "aborted_operator");
  EXPECT_EQ(status_setpoint(dm), 0.4);
}

TEST(TankctlExperiment, AbortEndsTheRunningOneAndIsRefusedWhenNoneRuns) {
  Daemon dm;
  std::string err;
  std::string out;
  const std::string run_dir = (dm.dir.path() / "run").string();
  Process none = Process::spawn({TANKCTL_BINARY, "experiment", "abort"}, dm.dir.path(), env_of(dm));
  EXPECT_EQ(none.wait(), 1);
  EXPECT_NE(none.stderr_text().find("no experiment is running: nothing to abort"), std::string::npos)
      << none.stderr_text();

  const fs::path file = write_experiment(dm.dir.path(), "long", {{"duration_s", 600}});
  Process p = Process::spawn({TANKCTL_BINARY, "experiment", "run", file.string(), "--out-dir",
                              (dm.dir.path() / "o").string()},
                             dm.dir.path(), env_of(dm));
  bool running = false;
  for (int i = 0; i < 200 && !running; ++i) {
    std::this_thread::sleep_for(25ms);
    Process a = Process::spawn({TANKCTL_BINARY, "experiment", "abort"}, dm.dir.path(), env_of(dm));
    running = a.wait() == 0;
  }
  ASSERT_TRUE(running);
  EXPECT_EQ(p.wait(), 1) << p.stderr_text();
  EXPECT_NE(p.stdout_text().find("aborted by an operator"), std::string::npos) << p.stdout_text();
}

TEST(TankctlExperiment, RepeatRunsItNTimesAndCompareSetsTheRigBesideTheTwin) {
  Daemon dm;
  const fs::path file = write_experiment(dm.dir.path(), "two-steps", {{"duration_s", 1.0},
      {"setpoint", {{{"at_s", 0}, {"m", 0.3}}, {{"at_s", 0.5}, {"m", 0.35}}}}});
  const fs::path out_dir = dm.dir.path() / "rep";
  Process p = Process::spawn({TANKCTL_BINARY, "experiment", "run", file.string(), "--out-dir", out_dir.string(),
                              "--repeat", "2"},
                             dm.dir.path(), env_of(dm));
  ASSERT_EQ(p.wait(30000ms), 0) << p.stderr_text() << p.stdout_text();
  for (const char* run : {"run-1", "run-2"}) {
    std::ifstream m(out_dir / run / "manifest.json");
    ASSERT_TRUE(m) << run << ": no manifest.json";
    EXPECT_EQ(json::parse(m)["result"], "passed") << run;
  }
  std::ifstream repeat_file(out_dir / "repeat.md");
  ASSERT_TRUE(repeat_file) << "no repeat.md";
  const std::string repeat((std::istreambuf_iterator<char>(repeat_file)), std::istreambuf_iterator<char>());
  EXPECT_NE(repeat.find("mean"), std::string::npos) << repeat;
  EXPECT_NE(repeat.find("| step 1 (-> 0.35 m, 0.5-1 s) | max |e| mm |"), std::string::npos) << repeat;

  // The twin plays the rig run's copies (the running configuration, the file).
  const fs::path rig = out_dir / "run-1";
  const fs::path twin = dm.dir.path() / "twin";
  const json manifest = json::parse(std::ifstream(rig / "manifest.json"));
  Process sim = Process::spawn({TANK_SIM_BINARY, "--config", (rig / manifest["config"]["copy"].get<std::string>()).string(),
                                "--experiment", (rig / "experiment" / "two-steps.json").string(), "--out-dir",
                                twin.string()},
                               dm.dir.path());
  ASSERT_EQ(sim.wait(30000ms), 0) << sim.stderr_text();
  Process cmp = Process::spawn({TANKCTL_BINARY, "experiment", "compare", rig.string(), twin.string(), "--figure",
                                (dm.dir.path() / "overlay.svg").string()},
                               dm.dir.path());
  ASSERT_EQ(cmp.wait(), 0) << cmp.stderr_text();
  EXPECT_GT(fs::file_size(dm.dir.path() / "overlay.svg"), 0U);
  EXPECT_GT(fs::file_size(twin / "figure.svg"), 0U);
  const std::string table = cmp.stdout_text();
  EXPECT_NE(table.find(" (tankd, sim), " + rig.string()), std::string::npos) << table;
  EXPECT_NE(table.find(" (tank-sim, twin), " + twin.string()), std::string::npos) << table;
  EXPECT_NE(table.find("| step 1 (-> 0.35 m, 0.5-1 s) | max |e| mm |"), std::string::npos) << table;

  // Runs of another experiment, and a folder that is no run, are refused by name.
  const fs::path other = write_experiment(dm.dir.path(), "other", {{"duration_s", 2.0}});
  Process sim2 = Process::spawn({TANK_SIM_BINARY, "--config", (rig / manifest["config"]["copy"].get<std::string>()).string(),
                                 "--experiment", other.string(), "--out-dir", (dm.dir.path() / "other-run").string()},
                                dm.dir.path());
  ASSERT_EQ(sim2.wait(30000ms), 0) << sim2.stderr_text();
  Process bad = Process::spawn({TANKCTL_BINARY, "experiment", "compare", rig.string(),
                                (dm.dir.path() / "other-run").string()},
                               dm.dir.path());
  EXPECT_EQ(bad.wait(), 78);
  EXPECT_NE(bad.stderr_text().find("these runs do not compare"), std::string::npos) << bad.stderr_text();
  Process none = Process::spawn({TANKCTL_BINARY, "experiment", "compare", dm.dir.path().string()}, dm.dir.path());
  EXPECT_EQ(none.wait(), 74);
  EXPECT_NE(none.stderr_text().find("manifest.json"), std::string::npos) << none.stderr_text();
}

}  // namespace
