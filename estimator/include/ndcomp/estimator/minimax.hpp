#pragma once
/// min over x of max_j |f_j(x)| for smooth 3-vector functions f_j of at most 6 unknowns: a
/// sequence of convex models. At the present x every norm is linearised, |f_j(x) + J_j dx|, the
/// largest of them minimised exactly within a trust region (norm_minimax.hpp), and the step taken
/// as far as the true largest norm falls (backtracking). It stops where the model proves that no
/// step lowers the maximum by more than `certificate`: optimal to first order. The problem says
/// what its model is (the minimum-zone registration solves its corners with a second model).

#include <algorithm>
#include <optional>
#include <string>
#include <utility>

#include "ndcomp/core/options.hpp"
#include "ndcomp/estimator/norm_minimax.hpp"

namespace ndcomp::est {

/// A problem as the solver sees it: the model at a point and the true value at a trial point.
/// `Vector` holds x (an Eigen vector of at most 6 components).
template <typename Vector>
class MinimaxProblem {
 public:
  virtual ~MinimaxProblem() = default;
  struct Model {
    double value = 0;        ///< the true largest norm at x
    NormMinimax step;        ///< the model's solution within the radius: the step dx and its value
    double lower_bound = 0;  ///< no dx within the radius does better to first order
  };
  /// The model at x, the point the solver holds (the last accepted trial, or the start).
  virtual Model model(const Vector& x, const NormMinimaxOptions& options) = 0;
  /// The true largest norm at a trial point.
  virtual double trial(const Vector& x) = 0;
  /// The last trial becomes the point held (a problem with state, e.g. feet on a path, keeps
  /// the trial's).
  virtual void accept_trial() = 0;
};

struct MinimaxOptions {
  /// Solved where the maximum is within this of the model's lower bound. The model itself is
  /// solved to a quarter of it.
  double certificate = 1e-9;
  double initial_radius = 1;  ///< of the trust region, in x's units
  double max_radius = 1;      ///< the region never grows beyond it
  int max_steps = 100;
  /// A trial is taken where the maximum falls by this share of what the model promised for it.
  double sufficient_decrease = 0.25;
  /// The step is cut by 4 while the maximum does not fall, down to this fraction of the model's
  /// step: then no descent is found.
  double shortest_step = 1e-6;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

enum class MinimaxTermination {
  kCertified,  ///< the maximum within `certificate` of the model's bound: optimal to first order
  kNoDescent,  ///< no step along the model's made the maximum fall
  kStepLimit,  ///< max_steps taken
};

template <typename Vector>
struct MinimaxSummary {
  Vector x;
  double value = 0;        ///< the largest norm at x
  double lower_bound = 0;  ///< the last model's bound
  int steps = 0;           ///< models solved
  MinimaxTermination termination = MinimaxTermination::kStepLimit;
  NormMinimax model;  ///< the last model's solution (its active terms start a nearby problem)
  [[nodiscard]] bool certified() const { return termination == MinimaxTermination::kCertified; }
};

template <typename Vector>
[[nodiscard]] MinimaxSummary<Vector> minimize_max(MinimaxProblem<Vector>& problem, Vector x,
                                                  const MinimaxOptions& options = {}) {
  require_valid(options, "MinimaxOptions");
  MinimaxSummary<Vector> out;
  out.x = std::move(x);
  NormMinimaxOptions model_options;
  model_options.gap = options.certificate / 4;
  double radius = options.initial_radius;
  for (; out.steps < options.max_steps; ++out.steps) {
    model_options.radius = radius;
    const typename MinimaxProblem<Vector>::Model m = problem.model(out.x, model_options);
    out.value = m.value;
    out.lower_bound = m.lower_bound;
    out.model = m.step;
    if (out.value - out.lower_bound <= options.certificate) {
      out.termination = MinimaxTermination::kCertified;
      ++out.steps;
      return out;
    }
    // As far along the model's step as the true maximum falls.
    const Vector dx = m.step.y;
    bool moved = false;
    double alpha = 1;
    for (; alpha > options.shortest_step && !moved; alpha /= 4) {
      const Vector next = out.x + alpha * dx;
      if (const double z = problem.trial(next);
          z < out.value - options.sufficient_decrease * alpha * (out.value - m.step.value)) {
        problem.accept_trial();
        out.x = next;
        out.value = z;
        moved = true;
      }
    }
    if (!moved) {
      out.termination = MinimaxTermination::kNoDescent;
      ++out.steps;
      return out;
    }
    // The trust region: wider after a full step, else twice the step taken.
    const double length = alpha * 4 * dx.norm();
    radius = std::min(options.max_radius, alpha == 0.25 ? std::max(radius, 2 * length) : std::max(2 * length, 1e-6));
  }
  out.termination = MinimaxTermination::kStepLimit;
  return out;
}

}  // namespace ndcomp::est
