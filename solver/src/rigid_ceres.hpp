// Rigid transforms in Ceres' templated residuals, shared by the fits that
// parameterise a pose as exponential coordinates about a nominal one
// (registration.cpp, led_survey.cpp). Internal to solver/src.
#pragma once

#include <ceres/rotation.h>

#include <Eigen/Core>

#include "ypsrig/solver/geometry.hpp"

namespace ypsrig::solver::detail {

template <class T>
using M3 = Eigen::Matrix<T, 3, 3>;
template <class T>
using V3 = Eigen::Matrix<T, 3, 1>;

// T0 · [Exp(omega), dt] (right rotation, additive translation) from p = [omega, dt].
template <class T>
void exp_about(const Rigid& T0, const T* p, M3<T>& R, V3<T>& t) {
  M3<T> dR;
  ceres::AngleAxisToRotationMatrix(p, dR.data());  // column-major, as Eigen's default
  R = T0.R.cast<T>() * dR;
  t = T0.t.cast<T>() + V3<T>(p[3], p[4], p[5]);
}

}  // namespace ypsrig::solver::detail
