#include "tank/experiment/run_folder.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <openssl/evp.h>

#include "tank/sys/build_info.hpp"

namespace tank::experiment {

namespace {

using Json = nlohmann::ordered_json;

Json number_or_null(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

std::string utc_iso8601(std::int64_t wall_ns) {
  const std::time_t s = static_cast<std::time_t>(wall_ns / 1000000000);
  const long ms = static_cast<long>((wall_ns % 1000000000) / 1000000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char date[32];
  std::strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%S", &tm);
  char millis[16];
  std::snprintf(millis, sizeof millis, ".%03dZ", static_cast<int>(ms));
  return std::string(date) + millis;
}

std::string host_name() {
  char buf[256] = {};
  return gethostname(buf, sizeof buf - 1) == 0 ? std::string(buf) : std::string("unknown");
}

Json window_json(const WindowMetrics& w, bool setpoint) {
  Json j;
  j["from_s"] = w.from_s;
  j["to_s"] = w.to_s;
  if (setpoint) {
    j["target_m"] = w.target_m;
    j["start_m"] = number_or_null(w.start_m);
  }
  j["max_abs_error_m"] = w.max_abs_error_m;
  j["iae_m_s"] = w.iae_m_s;
  j["ise_m2_s"] = w.ise_m2_s;
  if (setpoint) {
    j["overshoot_m"] = w.overshoot_m;
    j["settling_2pct_s"] = number_or_null(w.settling_2pct_s);
  }
  j["saturated_s"] = w.saturated_s;
  j["samples"] = w.samples;
  j["missing_samples"] = w.missing_samples;
  return j;
}

std::string fault_name(const config::Scenario& s, std::size_t i) {
  return "faults[" + std::to_string(i) + "] (" + config::to_string(s.faults[i].type) + ")";
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw std::runtime_error(path.string() + ": cannot write: " + std::strerror(errno));
}

}  // namespace

RunCopies run_copies(const std::filesystem::path& config_path, const std::filesystem::path& experiment_path) {
  return {std::filesystem::path("config") / config_path.filename(),
          std::filesystem::path("experiment") / experiment_path.filename()};
}

std::string sha256_hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &n, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("SHA-256: libcrypto's EVP_Digest failed");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < n; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 0xF];
  }
  return hex;
}

std::vector<std::string> run_failures(const config::Scenario& scenario, const RunMetricsResult& metrics,
                                      const RunInfo& info) {
  std::vector<std::string> failures = info.failures;
  for (std::size_t i = 0; i < metrics.fault_count; ++i) {
    if (!metrics.evidence[i].took_effect()) {
      const auto& f = scenario.faults[i];
      char window[96];
      std::snprintf(window, sizeof window, "%g s .. %g s", f.start_s, f.end_s);
      failures.push_back(fault_name(scenario, i) + ", scheduled " + window + ", never took effect in the run's " +
                         std::to_string(metrics.samples) + " cycles");
    }
  }
  return failures;
}

std::vector<std::string> write_run_folder(const std::filesystem::path& dir, const config::Scenario& scenario,
                                          const RunMetricsResult& metrics, const RunInfo& info) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir.string() + ": cannot create: " + ec.message());
  const std::vector<std::string> failures = run_failures(scenario, metrics, info);

  const RunCopies copies = run_copies(info.config_path, info.experiment_path);
  for (const auto* sub : {&copies.config, &copies.experiment}) {
    std::filesystem::create_directories(dir / sub->parent_path(), ec);
    if (ec) throw std::runtime_error((dir / sub->parent_path()).string() + ": cannot create: " + ec.message());
  }
  write_file(dir / copies.config, info.config_text);
  write_file(dir / copies.experiment, info.experiment_text);

  Json m;
  m["experiment"] = scenario.name;
  m["whole"] = window_json(metrics.whole, false);
  Json steps = Json::array();
  for (const auto& w : metrics.setpoints()) steps.push_back(window_json(w, true));
  m["setpoint_steps"] = steps;
  Json faults = Json::array();
  for (std::size_t i = 0; i < metrics.fault_count; ++i) {
    Json f = window_json(metrics.fault_windows[i], false);
    f["type"] = config::to_string(scenario.faults[i].type);
    faults.push_back(f);
  }
  m["fault_windows"] = faults;
  write_file(dir / "metrics.json", m.dump(2) + "\n");

  Json j;
  j["experiment"] = scenario.name;
  j["result"] = failures.empty() ? "passed" : "failed";
  j["failures"] = failures;
  j["runner"] = info.runner;
  j["driver"] = info.driver;
  j["version"] = TANK_VERSION;
  j["git"] = sys::git_description();
  j["host"] = host_name();
  j["started_utc"] = utc_iso8601(info.started_wall_ns);
  j["ended_utc"] = utc_iso8601(info.ended_wall_ns);
  j["config"] = {{"copy", copies.config.string()}, {"source", info.config_path.string()}, {"sha256", sha256_hex(info.config_text)}};
  j["experiment_file"] = {{"copy", copies.experiment.string()},
                          {"source", info.experiment_path.string()},
                          {"sha256", sha256_hex(info.experiment_text)}};
  j["law"] = info.law;
  j["tau_hat_s"] = info.tau_hat_s;
  j["period_s"] = info.period_s;
  j["duration_s"] = scenario.duration_s;
  j["cycles"] = metrics.samples;
  Json evidence = Json::array();
  for (std::size_t i = 0; i < metrics.fault_count; ++i) {
    const auto& f = scenario.faults[i];
    const auto& e = metrics.evidence[i];
    Json row;
    row["index"] = i;
    row["type"] = config::to_string(f.type);
    row["start_s"] = f.start_s;
    row["end_s"] = number_or_null(f.end_s);
    row["took_effect"] = e.took_effect();
    row["first_cycle"] = e.took_effect() ? Json(e.first_cycle) : Json(nullptr);
    row["first_t_s"] = number_or_null(e.first_t_s);
    row["last_cycle"] = e.took_effect() ? Json(e.last_cycle) : Json(nullptr);
    row["last_t_s"] = number_or_null(e.last_t_s);
    row["cycles"] = e.cycles;
    evidence.push_back(row);
  }
  j["faults"] = evidence;
  j["rerun"] = info.rerun;
  write_file(dir / "manifest.json", j.dump(2) + "\n");
  return failures;
}

}  // namespace tank::experiment
