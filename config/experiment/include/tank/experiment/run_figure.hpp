// The figures of experiment runs, in the paper's style (level and setpoint,
// tracking error, pump flow against time, the fault windows shaded): one
// run's figure in its run folder (figure.svg, written by both runners), and
// runs laid over each other (tankctl experiment compare --figure). Drawn with
// PLplot's SVG device, after the run, never from a real-time loop.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "tank/experiment/run_compare.hpp"

namespace tank::experiment {

// One run's traces, on the experiment's time.
struct RunSeries {
  std::string label;
  std::vector<double> t_s;
  std::vector<double> level_m;     // the level (NaN: none usable then)
  std::vector<double> setpoint_m;  // the setpoint in effect
  std::vector<double> flow_m3_s;   // the pump flow command after the safety layer
};

// A shaded window: a fault's [from_s, to_s).
struct FigureWindow {
  double from_s{0.0};
  double to_s{0.0};
  std::string label;  // "faults[0] leak"
};

// A run folder's traces (read_run_folder has read its manifest): its
// telemetry.ndjson (tankctl experiment run: the lines of the experiment) or
// else its samples.csv (tank-sim), by the fields' and columns' names,
// labelled as compare_runs labels it; its fault windows from the manifest.
// Throws std::runtime_error naming the file and what is wrong with it.
RunSeries read_run_series(const RunFolder& folder, std::vector<FigureWindow>* faults = nullptr);

// Writes the figure of `runs` (one: its own figure; several: laid over each
// other, a colour per run, the first's setpoint) to `svg`. Throws
// std::runtime_error naming the file when it cannot be written or a run has
// no samples.
void write_run_figure(const std::filesystem::path& svg, const std::string& title, std::span<const RunSeries> runs,
                      std::span<const FigureWindow> faults);

// A run folder's figure.svg, from its own files (read_run_series): what both
// runners write last. Throws std::runtime_error naming the file.
void write_folder_figure(const std::filesystem::path& dir, const std::string& title);

}  // namespace tank::experiment
