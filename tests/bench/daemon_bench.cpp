// Benchmarks of tankd's cycle and telemetry encoding (make bench).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <vector>

#include "tank/daemon/rt_loop.hpp"
#include "tank/ipc/telemetry_json.hpp"
#include "tank/hil/sim_driver.hpp"

namespace {

using namespace tank;

// The RT loop with the sim driver at 1 ms (one plant step per cycle), run
// back to back without sleeping on a simulated clock, each cycle also timed
// on its own for the p50/p99 (counters p50_ns, p99_ns, max_ns).
struct SimLoopBench {
  SimLoopBench() : config(bench_config()), driver(hil::sim_driver_params_from(config)) {
    driver.configure();
    driver.activate(now);
    loop.emplace(config, driver, daemon::LoopChannels{telemetry, commands, events});
    cycle_ns.reserve(1 << 24);
  }
  static config::Config bench_config() {
    auto c = config::load_config(TANK_SOURCE_DIR "/config/tankd.json");
    c.loop.period_ms = 1.0;
    c.sim.x0_m = 0.39;
    c.sim.sensor_noise_m = 0.0005;
    return c;
  }
  // One timed cycle; `on_sample` sees each telemetry sample it published.
  template <class OnSample>
  void cycle(OnSample&& on_sample) {
    now += 1'000'000;
    const auto t0 = std::chrono::steady_clock::now();
    loop->run_cycle(now, now);
    const auto t1 = std::chrono::steady_clock::now();
    if (cycle_ns.size() < cycle_ns.capacity()) cycle_ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    daemon::TelemetrySample sink;
    while (telemetry.pop(sink)) on_sample(sink);
    daemon::LoopEvent ev;
    while (events.pop(ev)) {
    }
  }
  void report(benchmark::State& state) {
    std::sort(cycle_ns.begin(), cycle_ns.end());
    auto pct = [&](double q) {
      return cycle_ns.empty() ? 0.0 : cycle_ns[static_cast<std::size_t>(q * static_cast<double>(cycle_ns.size() - 1))];
    };
    state.counters["p50_ns"] = pct(0.50);
    state.counters["p99_ns"] = pct(0.99);
    state.counters["max_ns"] = pct(1.0);
  }

  config::Config config;
  daemon::SpscRing<daemon::TelemetrySample> telemetry{1 << 12};
  daemon::SpscRing<daemon::RtCommand> commands{64};
  daemon::SpscRing<daemon::LoopEvent> events{1 << 10};
  hil::SimDriver driver;
  std::int64_t now{1'000'000'000};
  std::optional<daemon::RtLoop> loop;
  std::vector<double> cycle_ns;
};

void BM_CycleWithSimDriver(benchmark::State& state) {
  SimLoopBench b;
  for (auto _ : state) b.cycle([](const daemon::TelemetrySample&) {});
  b.report(state);
}
BENCHMARK(BM_CycleWithSimDriver);

// BM_CycleWithSimDriver with an experiment playing throughout: 64 setpoint
// entries (every other one a ramp, so the setpoint moves most cycles), no law
// switch (the same law as above, so that the difference is the playback);
// range(0) = 1: four faults emulated too (loss of effectiveness, a constant
// additive offset, sensor bias, sensor drift, all active, too small to trip
// the diagnosis); 2: the same with a sinusoidal additive offset (a sin() per
// cycle).
void BM_CycleWithExperiment(benchmark::State& state) {
  SimLoopBench b;
  daemon::ExperimentPlan* plan = b.loop->experiment_slot().claim();
  plan->duration_s = 1.0e9;
  plan->config_setpoint_m = b.config.control.setpoint_m;
  plan->config_mode = b.config.control.mode;
  for (std::size_t i = 0; i < config::kMaxSetpointSteps; ++i) {
    plan->schedule.setpoint[i] = {10.0 * static_cast<double>(i), 0.39 + 0.0001 * static_cast<double>(i % 5),
                                  i % 2 == 0 ? 0.0 : 8.0};
  }
  plan->schedule.setpoint_count = config::kMaxSetpointSteps;
  if (state.range(0) >= 1) {
    plan->emulate = true;
    const config::FaultType types[] = {config::FaultType::loss_of_effectiveness, config::FaultType::additive,
                                       config::FaultType::sensor_bias, config::FaultType::sensor_drift};
    for (const config::FaultType t : types) {
      config::FaultSpec& f = plan->faults[plan->fault_count++];
      f.type = t;
      f.alpha = 0.999;
      f.amplitude_m3_s = 1e-9;
      f.period_s = state.range(0) == 2 ? 10.0 : 0.0;
      f.offset_m = 1e-7;
      f.rate_m_s = 1e-12;
    }
  }
  b.loop->experiment_slot().publish();
  bool active = true;
  for (auto _ : state) b.cycle([&](const daemon::TelemetrySample& s) { active = active && s.experiment_active; });
  if (!active) state.SkipWithError("the experiment ended during the benchmark");
  b.report(state);
}
BENCHMARK(BM_CycleWithExperiment)->Arg(0)->Arg(1)->Arg(2);

void BM_EncodeTelemetryLine(benchmark::State& state) {
  daemon::TelemetrySample s;
  s.cycle = 123456;
  s.t_ns = 1'234'567'890'123;
  s.wall_ns = 1'765'000'000'000'000'000;
  s.state = control::SafetyState::running;
  s.mode = control::ControlMode::ftc;
  s.level_m = 0.3991;
  s.level_delayed_m = 0.3993;
  s.setpoint_m = 0.4;
  s.u_nom_m3_s = 3.7e-5;
  s.u_add_m3_s = 1.2e-6;
  s.u_m3_s = 3.82e-5;
  s.flow_m3_s = 3.82e-5;
  s.v_m2 = 4e-7;
  s.vdot_m2_s = -1e-7;
  s.sensor_age_ms = 0.4;
  s.plant_faults = 0b11;
  s.latency_ns = 45'000;
  s.compute_ns = 3'000;
  const ipc::TimingSummary timing{40.0, 400.0, 900.0, 10.0};
  std::uint64_t seq = 0;
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string line = ipc::encode_telemetry_line(s, seq++, timing);
    bytes += line.size();
    benchmark::DoNotOptimize(line.data());
  }
  state.counters["bytes_per_line"] = static_cast<double>(bytes) / static_cast<double>(seq);
}
BENCHMARK(BM_EncodeTelemetryLine);

}  // namespace
