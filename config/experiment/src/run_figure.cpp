#include "tank/experiment/run_figure.hpp"

#include <plplot.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include <nlohmann/json.hpp>

#include "tank/sys/exit_codes.hpp"

namespace tank::experiment {

namespace {

using Json = nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kLitresPerMinutePerM3S = 60000.0;
// A figure's traces are thinned to this many points each: an SVG of a
// 10 ms run would otherwise hold every cycle.
constexpr std::size_t kMaxPoints = 3000;

double number_or_nan(const Json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : kNaN;
}

bool read_telemetry(const std::filesystem::path& path, RunSeries& s) {
  std::ifstream in(path);
  if (!in) return false;
  std::size_t n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.empty()) continue;
    const Json j = Json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      throw std::runtime_error(path.string() + ":" + std::to_string(n) + ": not a JSON object");
    }
    const auto e = j.find("experiment");
    if (e == j.end() || !e->is_object() || !e->value("active", false)) continue;
    const double t = number_or_nan(*e, "t_s");
    if (!std::isfinite(t)) continue;
    s.t_s.push_back(t);
    s.level_m.push_back(number_or_nan(j, "level_m"));
    s.setpoint_m.push_back(number_or_nan(j, "setpoint_m"));
    s.flow_m3_s.push_back(number_or_nan(j, "flow_m3_s"));
  }
  return true;
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) out.push_back(cell);
  return out;
}

bool read_samples(const std::filesystem::path& path, RunSeries& s) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(path.string() + ": empty (no header)");
  const std::vector<std::string> header = split_csv(line);
  auto column = [&](std::string_view name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw std::runtime_error(path.string() + ": no column " + std::string(name));
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t ct = column("t_s"), cl = column("level_m"), cs = column("setpoint_m"), cf = column("flow_m3_s");
  std::size_t n = 1;
  while (std::getline(in, line)) {
    ++n;
    const std::vector<std::string> cells = split_csv(line);
    if (cells.size() != header.size()) {
      throw std::runtime_error(path.string() + ":" + std::to_string(n) + ": " + std::to_string(cells.size()) +
                               " cells, the header has " + std::to_string(header.size()));
    }
    auto value = [&](std::size_t c) { return std::strtod(cells[c].c_str(), nullptr); };
    s.t_s.push_back(value(ct));
    s.level_m.push_back(value(cl));
    s.setpoint_m.push_back(value(cs));
    s.flow_m3_s.push_back(value(cf));
  }
  return true;
}

// PLplot ends the process on a fatal error (plexit): say so, with the
// status of an internal error rather than a run's.
int on_plplot_exit(const char* message) {
  std::fprintf(stderr, "figure: PLplot failed: %s\n", message != nullptr ? message : "(no message)");
  return sys::kExitSoftware;
}

// The palette (colour map 0): 0 background, 1 axes and text, 2 the setpoint,
// 3 the fault shading, 4.. the runs.
constexpr int kRunColours[][3] = {{31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189},
                                  {255, 127, 14}, {140, 86, 75}, {227, 119, 194}, {23, 190, 207}};
constexpr int kNumRunColours = static_cast<int>(std::size(kRunColours));

// Draws the finite stretches of (x, y) as lines, thinned to kMaxPoints.
void draw(const std::vector<double>& x, const std::vector<double>& y, double scale) {
  const std::size_t stride = std::max<std::size_t>(1, (x.size() + kMaxPoints - 1) / kMaxPoints);
  std::vector<PLFLT> px;
  std::vector<PLFLT> py;
  auto flush = [&] {
    if (px.size() >= 2) plline(static_cast<PLINT>(px.size()), px.data(), py.data());
    px.clear();
    py.clear();
  };
  for (std::size_t i = 0; i < x.size(); i += stride) {
    const double v = y[i] * scale;
    if (!std::isfinite(v) || !std::isfinite(x[i])) {
      flush();
      continue;
    }
    px.push_back(x[i]);
    py.push_back(v);
  }
  flush();
}

struct Range {
  double lo{std::numeric_limits<double>::infinity()};
  double hi{-std::numeric_limits<double>::infinity()};
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  // With a margin; a flat or empty range still spans something.
  std::pair<double, double> padded(double at_least) const {
    if (!(hi >= lo)) return {0.0, at_least};
    const double span = std::max(hi - lo, at_least);
    return {lo - 0.08 * span, hi + 0.08 * span};
  }
};

}  // namespace

RunSeries read_run_series(const RunFolder& folder, std::vector<FigureWindow>* faults) {
  const std::filesystem::path& dir = folder.dir;
  RunSeries s;
  if (!read_telemetry(dir / "telemetry.ndjson", s) && !read_samples(dir / "samples.csv", s)) {
    throw std::runtime_error(dir.string() + ": neither telemetry.ndjson nor samples.csv (not a run folder?)");
  }
  const Json& manifest = folder.manifest;
  s.label = folder.label();
  if (faults != nullptr && manifest.contains("faults") && manifest["faults"].is_array()) {
    const double duration_s = number_or_nan(manifest, "duration_s");
    for (const Json& f : manifest["faults"]) {
      FigureWindow w;
      w.from_s = number_or_nan(f, "start_s");
      w.to_s = f.contains("end_s") && f["end_s"].is_number() ? f["end_s"].get<double>() : duration_s;
      w.label = "faults[" + std::to_string(f.value("index", 0)) + "] " + f.value("type", std::string("?"));
      if (std::isfinite(w.from_s) && std::isfinite(w.to_s)) faults->push_back(w);
    }
  }
  return s;
}

void write_run_figure(const std::filesystem::path& svg, const std::string& title, std::span<const RunSeries> runs,
                      std::span<const FigureWindow> faults) {
  if (runs.empty()) throw std::runtime_error(svg.string() + ": no run to draw");
  Range t;
  Range level;
  Range error_mm;
  Range flow;
  for (const RunSeries& r : runs) {
    if (r.t_s.empty()) throw std::runtime_error(svg.string() + ": the run " + r.label + " has no samples");
    for (std::size_t i = 0; i < r.t_s.size(); ++i) {
      t.add(r.t_s[i]);
      level.add(r.level_m[i]);
      level.add(r.setpoint_m[i]);
      error_mm.add((r.setpoint_m[i] - r.level_m[i]) * 1e3);
      flow.add(r.flow_m3_s[i] * kLitresPerMinutePerM3S);
    }
  }
  {
    // PLplot's own open failure would end the process: try the path first.
    std::ofstream probe(svg);
    if (!probe) throw std::runtime_error(svg.string() + ": cannot write");
  }
  // Time: the runs' own span, edge to edge.
  const double t0 = t.lo;
  const double t1 = t.hi > t.lo ? t.hi : t.lo + 1.0;
  const auto [l0, l1] = level.padded(0.01);
  const auto [e0, e1] = error_mm.padded(1.0);
  const auto [f0, f1] = flow.padded(0.1);

  plsexit(on_plplot_exit);
  plsdev("svg");
  plsfnam(svg.c_str());
  plsetopt("geometry", "1000x900");
  plscolbg(255, 255, 255);
  plscol0(1, 0, 0, 0);
  plscol0(2, 0, 0, 0);
  plscol0a(3, 120, 120, 120, 0.18);  // translucent: overlapping windows show darker
  for (int i = 0; i < kNumRunColours; ++i) plscol0(4 + i, kRunColours[i][0], kRunColours[i][1], kRunColours[i][2]);
  plinit();
  pladv(0);

  struct Panel {
    double y0, y1, lo, hi, scale;
    const char* ylabel;
    int which;  // 0 level, 1 error, 2 flow
  };
  const Panel panels[] = {{0.63, 0.86, l0, l1, 1.0, "level [m]", 0},
                          {0.36, 0.57, e0, e1, 1e3, "error [mm]", 1},
                          {0.09, 0.30, f0, f1, kLitresPerMinutePerM3S, "pump [L/min]", 2}};
  for (const Panel& p : panels) {
    plvpor(0.09, 0.97, p.y0, p.y1);
    plwind(t0, t1, p.lo, p.hi);
    plcol0(3);
    for (const FigureWindow& w : faults) {
      PLFLT xs[4] = {w.from_s, w.to_s, w.to_s, w.from_s};
      PLFLT ys[4] = {p.lo, p.lo, p.hi, p.hi};
      plfill(4, xs, ys);
    }
    plcol0(1);
    plwidth(1.0);
    plschr(0.0, 0.8);
    plbox("bcnst", 0.0, 0, "bcnstv", 0.0, 0);
    pllab(p.which == 2 ? "t [s] since the experiment's start" : "", p.ylabel, "");
    if (p.which == 1) plmtex("t", 0.6, 0.0, 0.0, "e = setpoint - level");
    if (p.which == 2) plmtex("t", 0.6, 0.0, 0.0, "the command after the safety layer");
    if (p.which == 0) {
      // Each window's name at its start, a line lower than the one before.
      for (std::size_t i = 0; i < faults.size(); ++i) {
        const double y = p.hi - (0.07 + 0.08 * static_cast<double>(i % 4)) * (p.hi - p.lo);
        plptex(faults[i].from_s, y, 1.0, 0.0, 0.0, (" " + faults[i].label).c_str());
      }
      // The setpoint, dashed, of the first run (the runs compared share it).
      plcol0(2);
      pllsty(2);
      draw(runs[0].t_s, runs[0].setpoint_m, 1.0);
      pllsty(1);
    }
    for (std::size_t k = 0; k < runs.size(); ++k) {
      const RunSeries& r = runs[k];
      plcol0(4 + static_cast<int>(k % kNumRunColours));
      plwidth(1.6);
      if (p.which == 0) {
        draw(r.t_s, r.level_m, 1.0);
      } else if (p.which == 1) {
        std::vector<double> e(r.t_s.size());
        for (std::size_t i = 0; i < e.size(); ++i) e[i] = r.setpoint_m[i] - r.level_m[i];
        draw(r.t_s, e, p.scale);
      } else {
        draw(r.t_s, r.flow_m3_s, p.scale);
      }
    }
  }
  // Title and, for several runs, which colour is which (two columns).
  plvpor(0.09, 0.97, 0.885, 0.995);
  plwind(0.0, 1.0, 0.0, 1.0);
  plcol0(1);
  plschr(0.0, 1.0);
  plptex(0.5, 0.85, 1.0, 0.0, 0.5, title.c_str());
  plschr(0.0, 0.72);
  if (runs.size() > 1) {
    for (std::size_t k = 0; k < runs.size(); ++k) {
      plcol0(4 + static_cast<int>(k % kNumRunColours));
      const double x = 0.5 * static_cast<double>(k % 2);
      const double y = 0.6 - 0.2 * static_cast<double>(k / 2);
      plptex(x, y, 1.0, 0.0, 0.0, (std::to_string(k + 1) + ": " + runs[k].label).c_str());
    }
  } else {
    plptex(0.5, 0.55, 1.0, 0.0, 0.5, (runs[0].label + "; the setpoint dashed, the fault windows shaded").c_str());
  }
  plend();
}

void write_folder_figure(const std::filesystem::path& dir, const std::string& title) {
  std::vector<FigureWindow> faults;
  const RunSeries series = read_run_series(read_run_folder(dir), &faults);
  write_run_figure(dir / "figure.svg", title, std::span(&series, 1), faults);
}

}  // namespace tank::experiment
