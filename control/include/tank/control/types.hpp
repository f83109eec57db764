// Fixed-size Eigen types shared by the control core.
#pragma once

#include <Eigen/Core>

namespace tank::control {

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;

}  // namespace tank::control
