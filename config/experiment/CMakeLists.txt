# tank::experiment: what an experiment's two runners (tank-sim, tankd with
# tankctl) share beyond its file (the reader is tank::config's): the
# schedule's playback and the run's metrics, pure and allocation-free per
# cycle, and the run folder they write after the run (manifest, metrics).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
tank_library(tank_experiment LAYER experiment
  SOURCES src/schedule_player.cpp src/run_metrics.cpp src/run_folder.cpp src/run_compare.cpp
  HEADERS include/tank/experiment/schedule_player.hpp include/tank/experiment/run_metrics.hpp
          include/tank/experiment/run_folder.hpp include/tank/experiment/run_compare.hpp
          include/tank/experiment/outcome.hpp include/tank/experiment/fault_emulation.hpp
  PUBLIC tank::config
  PRIVATE tank::build_info tank::sys OpenSSL::Crypto)

# The runs' figures (run_figure.hpp): PLplot's SVG device. A library of its
# own, so that only the runners (tank-sim, tankctl) link PLplot, not tankd.
pkg_check_modules(PLPLOT REQUIRED IMPORTED_TARGET plplot)
tank_library(tank_experiment_figures LAYER figures
  SOURCES src/run_figure.cpp
  HEADERS include/tank/experiment/run_figure.hpp
  PUBLIC tank::experiment
  PRIVATE tank::sys PkgConfig::PLPLOT)
