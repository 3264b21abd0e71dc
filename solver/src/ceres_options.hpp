// The solver's one Ceres configuration for its small dense fits: dense QR,
// tight tolerances (the fits are cheap; precision is what is asked), no log
// output, one thread (results do not depend on the machine). Internal.
#pragma once

#include <ceres/ceres.h>

namespace ypsrig::solver::detail {

inline ceres::Solver::Options dense_fit_options(int max_iterations) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.gradient_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  so.num_threads = 1;
  return so;
}

}  // namespace ypsrig::solver::detail
