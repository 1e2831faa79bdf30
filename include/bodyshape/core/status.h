// How an optimisation ended: a status in every Result struct (never an exception).
#pragma once

#include <string>

#include "bodyshape/core/enum_names.h"

namespace bodyshape {

enum class SolverStatus {
  kConverged,      ///< a tolerance was met
  kMaxIterations,  ///< stopped at the iteration limit (the result is usable, maybe not optimal)
  kFailed,         ///< the solver broke down (line search failure, non-finite energy)
};

inline constexpr EnumNames<SolverStatus, 3> kSolverStatusNames{
    {{SolverStatus::kConverged, "converged"},
     {SolverStatus::kMaxIterations, "max_iterations"},
     {SolverStatus::kFailed, "failed"}}};

inline const char* to_string(SolverStatus s) {
  return enum_name(kSolverStatusNames, s);
}

/// "converged", "max_iterations" or "failed"; InvalidInput naming them otherwise.
inline SolverStatus parse_solver_status(std::string_view name) {
  return parse_enum(kSolverStatusNames, name, "solver status");
}

/// Which solver minimises a least-squares energy of the posture (E_lnd, E_nn). The paper
/// minimises every energy with the quasi-Newton method L-BFGS-B (§6, Liu & Nocedal).
enum class SolverKind {
  kLbfgs,  ///< LBFGS++ L-BFGS on the energy and its gradient (the paper's choice)
  /// Levenberg–Marquardt written for few parameters and many residuals: the normal equations
  /// JᵀJ and Jᵀr are accumulated residual by residual (in parallel) without forming J, and the
  /// damped system is solved densely (LDLT). Written here because a general solver (Ceres)
  /// forms the 3n × 55 Jacobian and was measured about 10× slower to the same minimum.
  kNormalEquationsLm,
};

inline const char* to_string(SolverKind s) {
  constexpr EnumNames<SolverKind, 2> names{
      {{SolverKind::kLbfgs, "lbfgs"}, {SolverKind::kNormalEquationsLm, "normal-equations-lm"}}};
  return enum_name(names, s);
}

}  // namespace bodyshape
