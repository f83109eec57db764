#include "tank/hil/csv.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace tank::hil {

CsvWriter::CsvWriter(const std::string& path, const control::TankModel& model)
    : path_(path), model_(model), file_(std::fopen(path.c_str(), "w")) {
  if (file_ == nullptr) throw std::runtime_error(path + ": cannot open for writing: " + std::strerror(errno));
  std::fprintf(file_, "%s\n", kHeader);
}

CsvWriter::~CsvWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void CsvWriter::write(const SimSample& s) {
  const double delta_m_s = s.xdot_m_s - model_.f(s.xd_m) - model_.g(s.xd_m) * s.q_m3_s;
  std::fprintf(file_, "%.4f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.6g,%.9g,%.9g,%.9g,%.9g,%d,%.9g,%.9g,%.9g,%.9g,%s,%s,%.6g,%.6g,%.6g,%.9g\n", s.t_s, s.x_m,
               s.xd_m, s.xref_m, s.control.u_nom, s.control.u_add, s.control.u, s.q_m3_s, s.alpha, s.control.v,
               s.control.vdot, s.control.prediction_m, s.control.fault_rate_m_s, s.control.fault_detected ? 1 : 0,
               s.xdot_m_s, delta_m_s, s.pump_reported_m3_s, s.decision.flow_m3_s, control::to_string(s.decision.state),
               control::to_string(s.diagnosis.fault_class), s.diagnosis.residual_pump_m3_s,
               s.diagnosis.residual_mass_m_s, s.diagnosis.residual_jump_m, s.diagnosis.twin_level_m);
}

void CsvWriter::close() {
  if (file_ == nullptr) return;
  const bool failed = std::ferror(file_) != 0;
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (failed || rc != 0) throw std::runtime_error(path_ + ": write error: " + std::strerror(errno));
}

}  // namespace tank::hil
