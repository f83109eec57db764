// CSV log of a simulated run, one row per step, its columns named like
// telemetry's fields where they carry the same quantity (the naming rule):
//   t_s,level_m,level_delayed_m,setpoint_m,u_nom_m3_s,u_add_m3_s,u_m3_s,q_m3_s,
//   alpha,v_m2,vdot_m2_s,prediction_m,delta_hat_m_s,fault_detected,xdot_m_s,delta_m_s,
//   pump_reported_m3_s
// xdot_m_s is the plant's true rate over the step; delta_m_s the true lumped
// fault rate as the active law's model defines it (observer.hpp):
//   delta = xdot - f(xd) - g(xd) q
// with the controller's model (model.*, not sim.plant_model) at the plant's
// true x(t - d), and q the flow the pump delivered, q(t - tau). It is what the
// observer's delta_hat estimates when the controller's tau_hat is the plant's
// tau; with tau_hat != tau the observer also sees g (q(t - tau) - q(t - tau_hat)).
// pump_reported_m3_s is the pump's report of its delivered flow (PumpModel:
// at the pump, before the pipe, with flow_sensor_bias and sim.flow_noise_m3_s),
// nan when plant.pump_reports_flow is false.
#pragma once

#include <cstdio>
#include <string>

#include "tank/control/tank_model.hpp"
#include "tank/hil/simulator.hpp"

namespace tank::hil {

class CsvWriter {
 public:
  // `model`: the controller's model, for the delta column.
  // Throws std::runtime_error naming the file when it cannot be opened.
  CsvWriter(const std::string& path, const control::TankModel& model);
  ~CsvWriter();
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  static constexpr const char* kHeader =
      "t_s,level_m,level_delayed_m,setpoint_m,u_nom_m3_s,u_add_m3_s,u_m3_s,q_m3_s,alpha,v_m2,vdot_m2_s,prediction_m,"
      "delta_hat_m_s,fault_detected,xdot_m_s,delta_m_s,pump_reported_m3_s,flow_m3_s,state,fault_class,"
      "residual_pump_m3_s,residual_mass_m_s,residual_jump_m,twin_level_m";
  void write(const SimSample& s);
  // Flushes and closes; throws std::runtime_error on a write error.
  void close();

 private:
  std::string path_;
  control::TankModel model_;
  std::FILE* file_{nullptr};
};

}  // namespace tank::hil
