#include "ndcomp/estimator/norm_minimax.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "ndcomp/core/options.hpp"

namespace ndcomp::est {
namespace {

/// (y, t): the unknowns and the bound on every norm.
using Point = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 7, 1>;
using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7>;

double largest_norm(const std::vector<NormTerm>& terms, const SmallVector& y) {
  double v = 0;
  for (const NormTerm& k : terms) v = std::max(v, (k.a + k.b * y).norm());
  return v;
}

/// The gradient and Hessian of s t - sum log(t^2 - |a_j + B_j y|^2) - log(radius^2 - |y|^2) at
/// z (strictly inside).
void derivatives(const std::vector<NormTerm>& terms, double radius, const Point& z, double s, Point& g, Square& h) {
  const Eigen::Index n = z.size() - 1;
  const double t = z[n];
  g.setZero(n + 1);
  h.setZero(n + 1, n + 1);
  g[n] = s;
  for (const NormTerm& k : terms) {
    const Eigen::Vector3d u = k.a + k.b * z.head(n);
    const double w = t * t - u.squaredNorm();
    const Eigen::Matrix3d huu = (2 / w) * Eigen::Matrix3d::Identity() + (4 / (w * w)) * u * u.transpose();
    const Eigen::Vector3d hut = (-4 * t / (w * w)) * u;
    g.head(n) += k.b.transpose() * ((2 / w) * u);
    g[n] += -2 * t / w;
    h.topLeftCorner(n, n) += k.b.transpose() * huu * k.b;
    h.block(0, n, n, 1) += k.b.transpose() * hut;
    h(n, n) += (2 * t * t + 2 * u.squaredNorm()) / (w * w);
  }
  h.block(n, 0, 1, n) = h.block(0, n, n, 1).transpose();
  if (std::isfinite(radius)) {
    const SmallVector y = z.head(n);
    const double w = radius * radius - y.squaredNorm();
    g.head(n) += (2 / w) * y;
    h.topLeftCorner(n, n) += (2 / w) * Square::Identity(n, n) + (4 / (w * w)) * y * y.transpose();
  }
}

bool strictly_inside(const std::vector<NormTerm>& terms, double radius, const Point& z) {
  const Eigen::Index n = z.size() - 1;
  if (!(z.head(n).norm() < radius)) return false;
  for (const NormTerm& k : terms) {
    if (!((k.a + k.b * z.head(n)).norm() < z[n])) return false;
  }
  return true;
}

/// The dual point of the barrier's centre for weight s, made exactly feasible, and its value:
/// v_j = -2 u_j / (s w_j) (sum B_j^T v_j = 0 and sum |v_j| <= 1 at an exact centre), projected
/// onto sum B_j^T v_j = 0 and scaled into sum |v_j| <= 1.
double feasible_bound(const std::vector<NormTerm>& terms, std::vector<Eigen::Vector3d>& v) {
  const Eigen::Index n = terms.front().b.cols();
  SmallVector r = SmallVector::Zero(n);
  Square gram = Square::Zero(n, n);
  for (std::size_t j = 0; j < terms.size(); ++j) {
    r += terms[j].b.transpose() * v[j];
    gram += terms[j].b.transpose() * terms[j].b;
  }
  // r is orthogonal to the directions no term depends on (B_j w = 0 for all j gives r . w = 0):
  // a small ridge leaves them out of the solve.
  gram.diagonal().array() += 1e-15 * (1 + gram.diagonal().maxCoeff());
  const SmallVector c = gram.ldlt().solve(r);
  double total = 0;
  for (std::size_t j = 0; j < terms.size(); ++j) {
    v[j] -= terms[j].b * c;
    total += v[j].norm();
  }
  double bound = 0;
  for (std::size_t j = 0; j < terms.size(); ++j) bound -= v[j].dot(terms[j].a);
  return bound / std::max(1.0, total);
}

double lower_bound(const std::vector<NormTerm>& terms, const Point& z, double s) {
  const Eigen::Index n = z.size() - 1;
  const double t = z[n];
  std::vector<Eigen::Vector3d> v(terms.size());
  for (std::size_t j = 0; j < terms.size(); ++j) {
    const Eigen::Vector3d u = terms[j].a + terms[j].b * z.head(n);
    v[j] = (-2 / (s * (t * t - u.squaredNorm()))) * u;
  }
  return feasible_bound(terms, v);
}

/// A dual point from the terms within `band` of the largest at y: v_j = -lambda_j n_j, n_j the
/// unit residual, lambda >= 0 summing to 1 with the least |sum lambda_j B_j^T n_j| (equality-
/// constrained least squares, a term with a negative multiplier dropped), then made feasible as
/// above.
double active_bound(const std::vector<NormTerm>& terms, const SmallVector& y, double value, double band) {
  const Eigen::Index n = y.size();
  std::vector<std::size_t> active;
  std::vector<Eigen::Vector3d> unit(terms.size(), Eigen::Vector3d::Zero());
  for (std::size_t j = 0; j < terms.size(); ++j) {
    const Eigen::Vector3d u = terms[j].a + terms[j].b * y;
    if (u.norm() >= value - band && u.norm() > 0) {
      active.push_back(j);
      unit[j] = u / u.norm();
    }
  }
  while (!active.empty()) {
    const auto a = static_cast<Eigen::Index>(active.size());
    Eigen::MatrixXd g(n, a);
    for (Eigen::Index k = 0; k < a; ++k)
      g.col(k) = terms[active[static_cast<std::size_t>(k)]].b.transpose() * unit[active[static_cast<std::size_t>(k)]];
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(a + 1, a + 1);
    m.topLeftCorner(a, a) = g.transpose() * g;
    m.block(0, a, a, 1).setOnes();
    m.block(a, 0, 1, a).setOnes();
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(a + 1);
    rhs[a] = 1;
    const Eigen::VectorXd lambda = m.completeOrthogonalDecomposition().solve(rhs).head(a);
    Eigen::Index most_negative = 0;
    if (lambda.minCoeff(&most_negative) >= 0) {
      std::vector<Eigen::Vector3d> v(terms.size(), Eigen::Vector3d::Zero());
      for (Eigen::Index k = 0; k < a; ++k)
        v[active[static_cast<std::size_t>(k)]] = -lambda[k] * unit[active[static_cast<std::size_t>(k)]];
      return feasible_bound(terms, v);
    }
    active.erase(active.begin() + most_negative);
  }
  return -std::numeric_limits<double>::infinity();
}

/// The term farthest above t at y, if one is: terms.size() if none.
std::size_t term_above(const std::vector<NormTerm>& terms, const std::vector<std::size_t>& held, const SmallVector& y,
                       double t) {
  std::size_t worst = terms.size();
  double above = t * (1 + 1e-12) + 1e-15;
  for (std::size_t j = 0; j < terms.size(); ++j) {
    if (std::find(held.begin(), held.end(), j) != held.end()) continue;
    if (const double d = (terms[j].a + terms[j].b * y).norm(); d > above) {
      above = d;
      worst = j;
    }
  }
  return worst;
}

}  // namespace

bool solve_on_active_set(const std::vector<NormTerm>& terms, std::vector<std::size_t> active,
                         std::vector<double> weights, double radius, NormMinimax& out) {
  constexpr Eigen::Index kMost = 7;  // active terms: at most n + 1 at a vertex of the problem
  using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMost + 7, 1>;
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMost + 7, kMost + 7>;
  const Eigen::Index n = out.y.size();
  // The heaviest n + 1 terms at most (more cannot all be at the maximum in general).
  std::vector<std::size_t> order(active.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return weights[a] > weights[b]; });
  order.resize(std::min<std::size_t>(order.size(), static_cast<std::size_t>(n + 1)));
  std::vector<std::size_t> held;
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMost, 1> lambda(static_cast<Eigen::Index>(order.size()));
  for (std::size_t i = 0; i < order.size(); ++i) {
    held.push_back(active[order[i]]);
    lambda[static_cast<Eigen::Index>(i)] = std::max(weights[order[i]], 1e-3);
  }
  lambda /= lambda.sum();
  SmallVector y = out.y;
  double t = out.value;
  // Newton on the held terms; a term whose multiplier turns negative is let go, a term that
  // ends above the maximum is taken in (an active-set method).
  std::size_t entering = terms.size();
  for (int change = 0; change < 12 && !held.empty(); ++change) {
    const auto a = static_cast<Eigen::Index>(held.size());
    bool converged = false;
    for (int step = 0; step < 12 && !converged; ++step) {
      Matrix k = Matrix::Zero(n + 1 + a, n + 1 + a);
      Vector rhs = Vector::Zero(n + 1 + a);
      Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMost> g(n, a);
      for (Eigen::Index i = 0; i < a; ++i) {
        const NormTerm& term = terms[held[static_cast<std::size_t>(i)]];
        const Eigen::Vector3d u = term.a + term.b * y;
        const double d = u.norm();
        if (!(d > 0)) return false;
        const Eigen::Vector3d unit = u / d;
        g.col(i) = term.b.transpose() * unit;
        k.topLeftCorner(n, n) +=
            lambda[i] * term.b.transpose() * (Eigen::Matrix3d::Identity() - unit * unit.transpose()) * term.b / d;
        rhs[n + 1 + i] = t - d;
      }
      k.topLeftCorner(n, n).diagonal().array() += 1e-12 * (1 + k.topLeftCorner(n, n).diagonal().maxCoeff());
      k.block(0, n + 1, n, a) = g;
      k.block(n + 1, 0, a, n) = g.transpose();
      k.block(n, n + 1, 1, a).setOnes();
      k.block(n + 1, n, a, 1).setConstant(-1);
      rhs.head(n) = -g * lambda;
      rhs[n] = 1 - lambda.sum();
      Vector step_vector = k.partialPivLu().solve(rhs);
      if (!step_vector.allFinite()) return false;
      // A step out of the region is cut short: a term it raises above the held ones joins them.
      const bool out_of_region = !((y + step_vector.head(n)).norm() < radius);
      if (out_of_region) step_vector *= 0.5 * (radius - y.norm()) / step_vector.head(n).norm();
      y += step_vector.head(n);
      t += step_vector[n];
      lambda += step_vector.tail(a);
      converged = !out_of_region && step_vector.head(n + 1).lpNorm<Eigen::Infinity>() <= 1e-13 * (1 + t) &&
                  rhs.norm() <= 1e-12 * (1 + t);
      if (!converged && (entering = term_above(terms, held, y, t)) < terms.size()) break;
      if (out_of_region) return false;  // the held terms alone leave it
    }
    if (entering < terms.size()) {  // a term rose above the held ones on the way: held too
      if (a == kMost) return false;
      held.push_back(entering);
      lambda.conservativeResize(a + 1);
      lambda[a] = 0;
      entering = terms.size();
      continue;
    }
    if (!converged) return false;
    Eigen::Index most_negative = 0;
    if (lambda.minCoeff(&most_negative) < 0) {  // not active: its multiplier says so
      held.erase(held.begin() + most_negative);
      for (Eigen::Index i = most_negative; i + 1 < a; ++i) lambda[i] = lambda[i + 1];
      lambda.conservativeResize(a - 1);
      lambda /= lambda.sum();
      continue;
    }
    if (const std::size_t worst = term_above(terms, held, y, t); worst < terms.size()) {  // above the maximum: active
      if (a == kMost) return false;
      held.push_back(worst);
      lambda.conservativeResize(a + 1);
      lambda[a] = 0;
      continue;
    }
    if (!(y.norm() < radius)) return false;
    std::vector<Eigen::Vector3d> v(terms.size(), Eigen::Vector3d::Zero());
    for (Eigen::Index i = 0; i < a; ++i) {
      const NormTerm& term = terms[held[static_cast<std::size_t>(i)]];
      v[held[static_cast<std::size_t>(i)]] = -lambda[i] * (term.a + term.b * y).normalized();
    }
    const double value = largest_norm(terms, y);
    const double bound = feasible_bound(terms, v);
    if (value < out.value) {
      out.y = y;
      out.value = value;
    }
    out.lower_bound = std::max(out.lower_bound, bound);
    out.active = held;
    out.multipliers.assign(lambda.data(), lambda.data() + a);
    return true;
  }
  return false;
}

namespace {

/// The terms the barrier's dual at z weighs (sigma_j = 2 t / (s w_j) above 1 % of the largest),
/// with their weights: the active terms' guess.
void weighted_terms(const std::vector<NormTerm>& terms, const Point& z, double s, std::vector<std::size_t>& active,
                    std::vector<double>& weights) {
  const Eigen::Index n = z.size() - 1;
  const double t = z[n];
  std::vector<double> sigma(terms.size());
  for (std::size_t j = 0; j < terms.size(); ++j) {
    sigma[j] = 2 * t / (s * (t * t - (terms[j].a + terms[j].b * z.head(n)).squaredNorm()));
  }
  const double heaviest = *std::max_element(sigma.begin(), sigma.end());
  active.clear();
  weights.clear();
  for (std::size_t j = 0; j < terms.size(); ++j) {
    if (sigma[j] > 1e-2 * heaviest) {
      active.push_back(j);
      weights.push_back(sigma[j]);
    }
  }
}

/// An orthonormal basis of the directions some term changes with: the eigenvectors of
/// sum B_j^T B_j whose eigenvalue is above gain^2.
Square determined_directions(const std::vector<NormTerm>& terms, double gain) {
  const Eigen::Index n = terms.front().b.cols();
  Square gram = Square::Zero(n, n);
  for (const NormTerm& k : terms) gram += k.b.transpose() * k.b;
  const Eigen::SelfAdjointEigenSolver<Square> eigen(gram);
  Eigen::Index none = 0;  // eigenvalues ascending
  while (none < n && !(eigen.eigenvalues()[none] > gain * gain)) ++none;
  return eigen.eigenvectors().rightCols(n - none);
}

NormMinimax minimize_in_full(const std::vector<NormTerm>& terms, const NormMinimaxOptions& options,
                             const NormMinimax* start) {
  NormMinimax out;
  const Eigen::Index n = terms.empty() ? 0 : terms.front().b.cols();
  out.y = SmallVector::Zero(n);
  out.value = largest_norm(terms, out.y);
  if (terms.empty() || n == 0 || out.value == 0) {
    out.lower_bound = n == 0 ? out.value : 0;
    return out;
  }
  if (start != nullptr && !start->active.empty() &&
      std::all_of(start->active.begin(), start->active.end(), [&](std::size_t j) { return j < terms.size(); })) {
    NormMinimax polished = out;
    if (solve_on_active_set(terms, start->active, start->multipliers, options.radius, polished) &&
        polished.gap() <= options.gap) {
      polished.termination = NormMinimaxTermination::kActiveSet;
      return polished;
    }
  }
  const double nu = 2.0 * static_cast<double>(terms.size()) + (std::isfinite(options.radius) ? 2 : 0);
  Point z = Point::Zero(n + 1), g, dz;
  // Cold: well inside, the barrier's weight low. Warm (a nearby problem's solution given, so the
  // optimum is near y = 0): close to the cone's edge, the weight high, fewer centrings.
  const double slack = start != nullptr ? options.warm_slack : 1.0;
  z[n] = (1 + slack) * out.value;
  double s = nu / (slack * out.value);
  double polish_at = options.polish_gap;
  Square h;
  while (out.newton_steps < options.max_newton_steps) {
    // Centre for weight s: damped Newton steps (inside the Dikin ellipsoid: always feasible)
    // until the Newton decrement is small, then full steps.
    for (int step = 0; step < 100 && out.newton_steps < options.max_newton_steps; ++step) {
      derivatives(terms, options.radius, z, s, g, h);
      dz = -h.ldlt().solve(g);
      const double decrement = std::sqrt(std::max(0.0, -g.dot(dz)));
      if (!dz.allFinite()) break;
      ++out.newton_steps;
      Point next = z + (decrement > 0.25 ? 1 / (1 + decrement) : 1.0) * dz;
      if (!strictly_inside(terms, options.radius, next)) next = z + dz / (1 + decrement);
      if (!strictly_inside(terms, options.radius, next)) break;  // rounding at the cone's edge
      z = next;
      if (decrement < 1e-2) break;
    }
    const SmallVector y = z.head(n);
    const double value = largest_norm(terms, y);
    const double bound = lower_bound(terms, z, s);
    if (value < out.value) {
      out.y = y;
      out.value = value;
    }
    out.lower_bound = std::max({out.lower_bound, bound, active_bound(terms, out.y, out.value, 1e-7 * out.value)});
    if (out.gap() <= options.gap || nu / s < 1e-3 * options.gap) break;
    // Near the optimum the terms with a weight in the barrier's dual are the active ones: the
    // Newton polish on them ends it exactly (tried again only once the gap is 100 times less).
    if (out.gap() <= polish_at * out.value) {
      polish_at = out.gap() / (100 * out.value);
      std::vector<std::size_t> active;
      std::vector<double> weights;
      weighted_terms(terms, z, s, active, weights);
      NormMinimax polished = out;
      polished.y = y;
      polished.value = value;
      if (solve_on_active_set(terms, active, weights, options.radius, polished) && polished.gap() <= options.gap) {
        polished.termination = NormMinimaxTermination::kActiveSet;
        return polished;
      }
    }
    s *= options.barrier_growth;
  }
  weighted_terms(terms, z, s, out.active, out.multipliers);  // for the next nearby problem
  out.termination = out.gap() <= options.gap ? NormMinimaxTermination::kGapClosed : NormMinimaxTermination::kOpenGap;
  return out;
}

}  // namespace

NormMinimax minimize_max_norm(const std::vector<NormTerm>& terms, const NormMinimaxOptions& options,
                              const NormMinimax* start) {
  require_valid(options, "NormMinimaxOptions");
  if (terms.empty() || terms.front().b.cols() == 0) return minimize_in_full(terms, options, start);
  const Square basis = determined_directions(terms, options.undetermined_gain);
  const Eigen::Index n = terms.front().b.cols();
  if (basis.cols() == n) return minimize_in_full(terms, options, start);
  // y = V z in the determined directions V alone.
  std::vector<NormTerm> reduced(terms.size());
  for (std::size_t j = 0; j < terms.size(); ++j) {
    reduced[j].a = terms[j].a;
    reduced[j].b = terms[j].b * basis;
  }
  NormMinimax out = minimize_in_full(reduced, options, start);
  out.y = basis * out.y;  // no direction left: y = 0, and the bound is the value
  return out;
}

std::optional<std::string> NormMinimaxOptions::invalid() const {
  if (!(radius > 0)) return out_of_range("radius", radius, "> 0");
  if (!(undetermined_gain >= 0)) return out_of_range("undetermined_gain", undetermined_gain, ">= 0");
  if (!(gap > 0)) return out_of_range("gap", gap, "> 0");
  if (!(barrier_growth > 1)) return out_of_range("barrier_growth", barrier_growth, "> 1");
  if (!(polish_gap >= 0)) return out_of_range("polish_gap", polish_gap, ">= 0");
  if (!(warm_slack > 0)) return out_of_range("warm_slack", warm_slack, "> 0");
  if (max_newton_steps < 0) return out_of_range("max_newton_steps", max_newton_steps, ">= 0");
  return std::nullopt;
}

}  // namespace ndcomp::est
