#include "tank/experiment/run_compare.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

namespace tank::experiment {

namespace {

using Json = nlohmann::json;

Json read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open (not a run folder?)");
  try {
    return Json::parse(in);
  } catch (const Json::parse_error& e) {
    throw std::runtime_error(path.string() + ": not JSON: " + e.what());
  }
}

// A metric of a window: its key, how the table shows it, its scale.
struct Metric {
  const char* key;
  const char* shown;
  double scale;
  bool setpoint_only;
};
constexpr Metric kMetrics[] = {
    {"max_abs_error_m", "max |e| mm", 1e3, false},  {"iae_m_s", "IAE mm*s", 1e3, false},
    {"ise_m2_s", "ISE mm^2*s", 1e6, false},         {"overshoot_m", "overshoot mm", 1e3, true},
    {"settling_2pct_s", "settling 2 % s", 1.0, true}, {"saturated_s", "saturated s", 1.0, false},
};

std::string num(const Json& v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
  return buf;
}

std::string cell(double v) {
  if (!std::isfinite(v)) return "never";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// The window's name in a row: "step 1 (0.2 -> 0.4 m)", "faults[0] leak".
std::string window_name(const Json& w, bool setpoint, std::size_t i) {
  char buf[96];
  if (setpoint) {
    std::snprintf(buf, sizeof buf, "step %zu (-> %.3g m, %.4g-%.4g s)", i, w.at("target_m").get<double>(),
                  w.at("from_s").get<double>(), w.at("to_s").get<double>());
  } else {
    std::snprintf(buf, sizeof buf, "faults[%zu] %s (%.4g-%.4g s)", i, w.at("type").get<std::string>().c_str(),
                  w.at("from_s").get<double>(), w.at("to_s").get<double>());
  }
  return buf;
}

const Json& windows(const RunFolder& r, const char* key) {
  const auto it = r.metrics.find(key);
  if (it == r.metrics.end() || !it->is_array()) {
    throw std::invalid_argument((r.dir / "metrics.json").string() + ": no " + key + " list");
  }
  return *it;
}

// Every run has the first's windows: as many, at the same times.
void check_same_windows(const std::vector<RunFolder>& runs, const char* key) {
  const Json& first = windows(runs[0], key);
  for (const auto& r : runs) {
    const Json& w = windows(r, key);
    if (w.size() != first.size()) {
      throw std::invalid_argument(r.dir.string() + ": " + std::to_string(w.size()) + " " + key + ", " +
                                  runs[0].dir.string() + ": " + std::to_string(first.size()) +
                                  ": the runs are not of one experiment");
    }
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (w[i].at("from_s") != first[i].at("from_s") || w[i].at("to_s") != first[i].at("to_s")) {
        throw std::invalid_argument(r.dir.string() + ": " + key + "[" + std::to_string(i) + "] spans " +
                                    num(w[i].at("from_s")) + "-" + num(w[i].at("to_s")) + " s, " +
                                    runs[0].dir.string() + "'s " + num(first[i].at("from_s")) + "-" +
                                    num(first[i].at("to_s")) + " s: the runs are not of one experiment");
      }
    }
  }
}

double value_of(const Json& w, const Metric& m) {
  const auto it = w.find(m.key);
  if (it == w.end() || it->is_null()) return std::numeric_limits<double>::infinity();  // never settled
  return it->get<double>() * m.scale;
}

}  // namespace

std::string RunFolder::label() const {
  auto text = [&](const char* key) {
    const auto it = manifest.find(key);
    return it != manifest.end() && it->is_string() ? it->get<std::string>() : std::string("?");
  };
  return text("experiment") + " " + text("law") + " (" + text("runner") + ", " + text("driver") + ")";
}

RunFolder read_run_folder(const std::filesystem::path& dir) {
  RunFolder r;
  r.dir = dir;
  r.manifest = read_json(dir / "manifest.json");
  r.metrics = read_json(dir / "metrics.json");
  return r;
}

std::string compare_runs(const std::vector<RunFolder>& runs) {
  if (runs.empty()) throw std::invalid_argument("no run to compare");
  check_same_windows(runs, "setpoint_steps");
  check_same_windows(runs, "fault_windows");
  const bool stats = runs.size() >= 2;
  std::ostringstream out;
  out << "| window | metric |";
  for (std::size_t i = 0; i < runs.size(); ++i) out << " " << i + 1 << " |";
  if (stats) out << " mean | std dev | range |";
  out << "\n|---|---|";
  for (std::size_t i = 0; i < runs.size(); ++i) out << "---|";
  if (stats) out << "---|---|---|";
  out << "\n";
  for (const char* key : {"setpoint_steps", "fault_windows"}) {
    const bool setpoint = std::string(key) == "setpoint_steps";
    const Json& first = windows(runs[0], key);
    for (std::size_t i = 0; i < first.size(); ++i) {
      const std::string name = window_name(first[i], setpoint, i);
      for (const Metric& m : kMetrics) {
        if (m.setpoint_only && !setpoint) continue;
        out << "| " << name << " | " << m.shown << " |";
        std::vector<double> v;
        for (const auto& r : runs) {
          v.push_back(value_of(windows(r, key)[i], m));
          out << " " << cell(v.back()) << " |";
        }
        if (stats) {
          const bool all_finite = std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
          double mean = 0.0;
          for (double x : v) mean += x;
          mean /= static_cast<double>(v.size());
          double var = 0.0;
          for (double x : v) var += (x - mean) * (x - mean);
          const double sd = std::sqrt(var / static_cast<double>(v.size() - 1));  // the sample's
          const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
          if (all_finite) {
            out << " " << cell(mean) << " | " << cell(sd) << " | " << cell(*lo) << " .. " << cell(*hi) << " |";
          } else {
            out << " – | – | " << cell(*lo) << " .. " << cell(*hi) << " |";
          }
        }
        out << "\n";
      }
    }
  }
  out << "\n";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    out << i + 1 << ": " << runs[i].label() << ", " << runs[i].dir.string();
    const auto res = runs[i].manifest.find("result");
    if (res != runs[i].manifest.end() && res->is_string() && res->get<std::string>() != "passed") {
      out << " (" << res->get<std::string>() << ")";
    }
    out << "\n";
  }
  return out.str();
}

}  // namespace tank::experiment
