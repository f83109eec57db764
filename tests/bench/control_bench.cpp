// Benchmarks of the control core and the offline simulator (make bench).
// Goal: the 150 s scenario at 1 ms steps in <= 3 ms, 50,000 x real time
// (docs/performance.md#benchmarks-make-bench).
#include <benchmark/benchmark.h>

#include <vector>

#include "tank/config/config.hpp"
#include "tank/control/controller.hpp"
#include "tank/control/diagnosis.hpp"
#include "tank/hil/simulator.hpp"

namespace {

tank::config::Run loe30() {
  return tank::config::load_run(TANK_SOURCE_DIR "/config/tankd.json",
                                std::filesystem::path(TANK_SOURCE_DIR "/config/scenarios/loe30-leak.json"));
}

void controller_step(benchmark::State& state, tank::control::ControlMode mode) {
  auto run = loe30();
  run.config.control.mode = mode;
  std::vector<tank::control::Vec<1>> storage(
      tank::control::TankController::storage_capacity(run.config.control, run.config.model.delay_s,
                                                      run.config.sim.step_s));
  tank::control::TankController c(tank::control::TankModel(run.config.model.tank), run.config.control, storage,
                                  run.config.model.delay_s, run.config.sim.step_s);
  double level_m = 0.39;
  for (auto _ : state) {
    const auto out = c.step(level_m);
    benchmark::DoNotOptimize(out);
    level_m += 1e-7;
  }
}

// The law and the diagnosis beside it, as one cycle of tankd runs them (the
// config's mode). Goal: <= 1.25 x BM_ControllerStep before the diagnosis
// (docs/performance.md).
void BM_ControllerAndDiagnosisStep(benchmark::State& state) {
  auto run = loe30();
  std::vector<tank::control::Vec<1>> storage(
      tank::control::TankController::storage_capacity(run.config.control, run.config.model.delay_s,
                                                      run.config.sim.step_s));
  tank::control::TankController c(tank::control::TankModel(run.config.model.tank), run.config.control, storage,
                                  run.config.model.delay_s, run.config.sim.step_s);
  tank::control::DiagnosisParams p;
  p.rig.sensor_noise_m = 1e-3;
  p.step_s = run.config.sim.step_s;
  p.delay_s = run.config.model.delay_s;
  std::vector<tank::control::Vec<1>> flow(tank::control::Diagnoser::flow_storage(p));
  std::vector<tank::control::Vec<1>> twin(tank::control::Diagnoser::twin_storage(p));
  tank::control::Diagnoser d(tank::control::TankModel(run.config.model.tank), p, flow, twin);
  double level_m = 0.39;
  double wiggle = 1e-3;
  double t_s = 0.0;
  for (auto _ : state) {
    const auto out = c.step(level_m);
    tank::control::DiagnosisInput in;
    in.t_s = t_s;
    t_s += p.step_s;
    in.fresh_level = true;
    in.level_m = level_m;
    in.level_delayed_m = out.xd_m;
    in.commanded_flow_m3_s = out.u;
    in.flow_fresh = true;
    in.reported_flow_m3_s = out.u;
    in.setpoint_m = out.xref_m;
    const auto diag = d.step(in);
    benchmark::DoNotOptimize(out);
    benchmark::DoNotOptimize(diag);
    wiggle = -wiggle;  // a noisy reading: no flatline
    level_m += 1e-7 + wiggle;
  }
}
BENCHMARK(BM_ControllerAndDiagnosisStep);

// The config's mode (ftc).
void BM_ControllerStep(benchmark::State& state) { controller_step(state, loe30().config.control.mode); }
BENCHMARK(BM_ControllerStep);

void BM_ControllerStepActiveFtc(benchmark::State& state) {
  controller_step(state, tank::control::ControlMode::active_ftc);
}
BENCHMARK(BM_ControllerStepActiveFtc);

void BM_SimulatedStep(benchmark::State& state) {
  // Plant + controller + metrics for one step, on a scenario long enough never to end.
  const auto run = loe30();
  auto scenario = run.scenario;
  scenario.duration_s = 1.0e6;
  tank::hil::Simulator sim(run.config, scenario);
  for (auto _ : state) {
    const auto s = sim.step();
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_SimulatedStep);

void whole_scenario(benchmark::State& state, tank::control::ControlMode mode) {
  auto run = loe30();
  run.config.control.mode = mode;
  for (auto _ : state) {
    tank::hil::Simulator sim(run.config, run.scenario);
    const auto m = sim.run();
    benchmark::DoNotOptimize(m);
  }
  state.counters["realtime_factor"] = benchmark::Counter(run.scenario.duration_s, benchmark::Counter::kIsIterationInvariantRate);
}

// The config's mode (ftc).
void BM_WholeScenario150s(benchmark::State& state) { whole_scenario(state, loe30().config.control.mode); }
BENCHMARK(BM_WholeScenario150s)->Unit(benchmark::kMillisecond);

// The nominal law alone: the estimators still run (they run in every mode).
void BM_WholeScenario150sNominal(benchmark::State& state) {
  whole_scenario(state, tank::control::ControlMode::nominal);
}
BENCHMARK(BM_WholeScenario150sNominal)->Unit(benchmark::kMillisecond);

// Goal: <= 1.5 x BM_WholeScenario150s in the same run
// (docs/performance.md#the-cost-of-the-active-law).
void BM_WholeScenario150sActiveFtc(benchmark::State& state) {
  whole_scenario(state, tank::control::ControlMode::active_ftc);
}
BENCHMARK(BM_WholeScenario150sActiveFtc)->Unit(benchmark::kMillisecond);

}  // namespace
