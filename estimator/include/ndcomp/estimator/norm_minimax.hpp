#pragma once
/// min over y of max_j |a_j + B_j y|: the largest of several Euclidean norms of affine functions
/// made as small as it gets, a convex problem (a second-order cone program). The minimum-zone
/// registration solves it at every step (its linear model at the present transform); it is
/// general and small (y of at most 6 components, a few dozen terms), so it is solved here by a
/// primal log-barrier method with damped Newton steps (the barrier -log(t^2 - |u|^2) is
/// self-concordant: the damped step never leaves the cone and always descends), and the result
/// carries a lower bound from a dual feasible point: the certificate that no y does better.

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace ndcomp::est {

/// Up to 6 unknowns, with no allocation.
using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;
using TermMatrix = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 6>;

/// One term |a + B y| of the maximum.
struct NormTerm {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  TermMatrix b;
};

struct NormMinimaxOptions {
  /// y stays within |y| <= radius (a trust region). Infinite: no bound.
  double radius = std::numeric_limits<double>::infinity();
  /// y is held at 0 along the directions w no term changes with: |B_j w| <= undetermined_gain
  /// |w| for every j (the stacked B's singular values at most this). The problem is solved in
  /// the directions left, and the bound holds there.
  double undetermined_gain = 1e-9;
  double gap = 1e-11;          ///< stop where value - lower_bound is below this
  double barrier_growth = 30;  ///< the barrier's weight grows by this between centrings
  double polish_gap = 1e-1;    ///< relative gap from which the active terms' Newton polish is tried
  double warm_slack = 1e-3;    ///< a warm start's first bound is this much above the largest norm
  int max_newton_steps = 600;  ///< in all (not seen reached on the registrations)
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// How minimize_max_norm ended.
enum class NormMinimaxTermination {
  kGapClosed,  ///< the barrier brought value and bound within options.gap (or nothing to solve)
  kActiveSet,  ///< Newton on the active terms ended it exactly (solve_on_active_set)
  kOpenGap,    ///< the step limit, or rounding at the cone's edge, ended it with the gap open
};

struct NormMinimax {
  SmallVector y;
  double value = 0;  ///< max_j |a_j + B_j y| at y
  /// No y gives less, within the radius or not: -sum v_j . a_j for v with sum |v_j| <= 1 and
  /// sum B_j^T v_j = 0 (a dual feasible point).
  double lower_bound = 0;
  int newton_steps = 0;
  NormMinimaxTermination termination = NormMinimaxTermination::kGapClosed;
  /// The terms at the maximum and their multipliers (empty where the barrier ended it): a
  /// nearby problem starts from them.
  std::vector<std::size_t> active;
  std::vector<double> multipliers;
  [[nodiscard]] double gap() const { return value - lower_bound; }
};

/// Newton's method on the optimality conditions with the terms `active` held at the maximum
/// (|a_j + B_j y| = t, sum lambda_j B_j^T n_j = 0, sum lambda_j = 1; n_j the unit residual),
/// from out.y and out.value with these multipliers: an active-set method, a term whose
/// multiplier turns negative let go, a term that rises above the held ones taken in. True where
/// it converged to a point no other term exceeds, inside the radius, with multipliers >= 0: the
/// optimum; out then holds it if it is lower, its bound, its active terms and their multipliers.
/// False, and out as it was, otherwise. A local method: it starts near the optimum with the
/// active terms or nearly (minimize_max_norm calls it once its barrier has found them, or with
/// a nearby problem's); it does not search for the set.
bool solve_on_active_set(const std::vector<NormTerm>& terms, std::vector<std::size_t> active,
                         std::vector<double> multipliers, double radius, NormMinimax& out);

/// Every term's B has the same number of columns, at most 6. `start`: the solution of a nearby problem
/// with the same terms (its active terms are tried first, by Newton steps alone).
[[nodiscard]] NormMinimax minimize_max_norm(const std::vector<NormTerm>& terms, const NormMinimaxOptions& options = {},
                                            const NormMinimax* start = nullptr);

}  // namespace ndcomp::est
