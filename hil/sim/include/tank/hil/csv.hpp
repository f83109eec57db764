// CSV log of a simulated run, one row per step:
//   t,x,xd,xref,u_nom,u_add,u,q,alpha,V,Vdot,P,delta_hat,fault_detected,xdot,delta
// xdot is the plant's true rate over the step; delta the true lumped fault
// rate as the active law's model defines it (observer.hpp):
//   delta = xdot - f(xd) - g(xd) q
// with the controller's model (model.*, not sim.plant_model) at the plant's
// true x(t - d), and q the flow the pump delivered, q(t - tau). It is what the
// observer's delta_hat estimates when the controller's tau_hat is the plant's
// tau; with tau_hat != tau the observer also sees g (q(t - tau) - q(t - tau_hat)).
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
      "t,x,xd,xref,u_nom,u_add,u,q,alpha,V,Vdot,P,delta_hat,fault_detected,xdot,delta";
  void write(const SimSample& s);
  // Flushes and closes; throws std::runtime_error on a write error.
  void close();

 private:
  std::string path_;
  control::TankModel model_;
  std::FILE* file_{nullptr};
};

}  // namespace tank::hil
