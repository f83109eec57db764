# tank::control: f and g (eqs. 32-33), the laws, the delay line, the observer,
# predictor and detector of active FTC, the controller and the safety layer.
# Pure math: no I/O, no clock, no allocation.
tank_library(tank_control LAYER control
  SOURCES src/control.cpp
  HEADERS include/tank/control/types.hpp include/tank/control/tank_model.hpp include/tank/control/delay_line.hpp
          include/tank/control/laws.hpp include/tank/control/ring.hpp
          include/tank/control/observer.hpp include/tank/control/controller_cycle.hpp
          include/tank/control/predictor.hpp include/tank/control/fault_detector.hpp
          include/tank/control/active_ftc.hpp include/tank/control/controller.hpp include/tank/control/safety.hpp
          include/tank/control/name_table.hpp include/tank/control/control_mode.hpp
          include/tank/control/diagnosis_types.hpp
  PUBLIC Eigen3::Eigen)
