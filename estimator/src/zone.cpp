#include "ndcomp/estimator/zone.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <tbb/parallel_for.h>

namespace ndcomp::est {
namespace {

Eigen::Matrix3d rot_x(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
Eigen::Matrix3d rot_y(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d rot_z(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

/// d/da of a rotation about a principal axis: the rotation by a + 90 deg, without its fixed part.
Eigen::Matrix3d drot(int axis, double a) {
  Eigen::Matrix3d d = Eigen::Matrix3d::Zero();
  const double c = std::cos(a), s = std::sin(a);
  const int i = (axis + 1) % 3, j = (axis + 2) % 3;
  d(i, i) = -s;
  d(i, j) = -c;
  d(j, i) = c;
  d(j, j) = -s;
  return d;
}

}  // namespace

Eigen::Matrix3d RigidTransform::rotation() const { return rot_z(rz) * rot_y(ry) * rot_x(rx); }

MinimumZone::MinimumZone(const IdealPath& path, const ZoneOptions& options)
    : path_(path), options_(options), scale_(std::max(1.0, path.radius())),
      rotation_bound_(options.max_rotation_rad * scale_) {}

bool MinimumZone::within_bound(const std::array<double, 6>& x) const {
  return std::fabs(x[0]) <= rotation_bound_ && std::fabs(x[1]) <= rotation_bound_ && std::fabs(x[2]) <= rotation_bound_;
}

RigidTransform MinimumZone::from(const double* x) const {
  // Rotation about the path's centre c0, then T: M c = R (c - c0) + c0 + T.
  RigidTransform m;
  m.rx = x[0] / scale_;
  m.ry = x[1] / scale_;
  m.rz = x[2] / scale_;
  const Vec3 c0 = path_.center();
  m.t = Vec3(x[3], x[4], x[5]) + c0 - m.rotation() * c0;
  return m;
}

RigidTransform MinimumZone::transform() const { return from(x_.data()); }

MinimumZone::Pose MinimumZone::pose(const double* x) const {
  Pose o;
  o.a = x[0] / scale_;
  o.b = x[1] / scale_;
  o.g = x[2] / scale_;
  o.ra = rot_x(o.a);
  o.rb = rot_y(o.b);
  o.rg = rot_z(o.g);
  o.r = o.rg * o.rb * o.ra;
  o.t = Vec3(x[3], x[4], x[5]);
  return o;
}

Vec3 MinimumZone::matched(Sample& s, const Pose& o, Search search) const {
  if (options_.matching == Matching::kPaper) return s.pair;
  const Vec3 c0 = path_.center();
  const Vec3 q = o.r.transpose() * (s.p - c0 - o.t) + c0;  // the sample in the ideal path's frame
  s.foot = search == Search::kWholePath ? path_.foot_near(q, s.foot) : path_.follow(q, s.foot);
  return s.foot.point;
}

Vec3 MinimumZone::placed(const Pose& o, const Vec3& c) const {
  const Vec3& c0 = path_.center();
  return o.r * (c - c0) + c0 + o.t;
}

double MinimumZone::evaluate(Sample& s, const Pose& o, Search search) const {
  return (placed(o, matched(s, o, search)) - s.p).norm();
}

MinimumZone::Linear MinimumZone::linearise(Sample& s, const Pose& o) const {
  const Vec3 ideal = matched(s, o, Search::kBranch), c = ideal - path_.center();
  Linear l;
  l.r = placed(o, ideal) - s.p;
  l.d = l.r.norm();
  // The matched point's motion with M (the foot held: it is optimal, so its own motion is of
  // second order), without the part along the curve, which only slides the foot (except at a
  // piece's end, where the foot stays).
  l.j.col(0) = o.rg * o.rb * drot(0, o.a) * c / scale_;
  l.j.col(1) = o.rg * drot(1, o.b) * o.ra * c / scale_;
  l.j.col(2) = drot(2, o.g) * o.rb * o.ra * c / scale_;
  l.j.rightCols<3>().setIdentity();
  if (options_.matching == Matching::kZone && s.foot.u > 0 && s.foot.u < path_.length(s.foot.piece)) {
    const Vec3 tangent = o.r * path_.tangent(s.foot.piece, s.foot.u);
    if (tangent.squaredNorm() > 0) {
      const Vec3 u = tangent.normalized();
      l.j -= u * (u.transpose() * l.j);
    }
  }
  const Vec3 n = l.d > 0 ? Vec3(l.r / l.d) : Vec3::Zero();
  l.g = l.j.transpose() * n;
  return l;
}

double MinimumZone::distance(std::size_t j, const RigidTransform& m) const {
  const Sample& s = samples_[j];
  if (options_.matching == Matching::kPaper) return (m.apply(s.pair) - s.p).norm();
  const Vec3 q = m.rotation().transpose() * (s.p - m.t);
  return path_.foot(q).distance;
}

double MinimumZone::push(const Vec3& actual) {
  Sample s;
  s.p = actual;
  s.foot = samples_.empty() ? path_.foot(actual) : samples_.back().foot;
  if (options_.matching == Matching::kPaper) s.pair = path_.foot(actual).point;
  const double d = evaluate(s, pose(x_.data()));
  samples_.push_back(s);
  if (samples_.size() % kBlock == 0) add_block(pose(reference_x_.data()));
  return d;
}

void MinimumZone::add(const Vec3& actual) {
  if (push(actual) <= xi_ + options_.tolerance_mm) return;
  support_.push_back(samples_.size() - 1);
  solve(kRounds);
}

void MinimumZone::add_all(const std::vector<Vec3>& actual) {
  // The farthest sample starts the support set; each round adds the farthest still outside.
  double farthest = -1;
  std::size_t start = samples_.size();
  for (const Vec3& p : actual) {
    if (const double d = push(p); d > farthest) {
      farthest = d;
      start = samples_.size() - 1;
    }
  }
  if (farthest <= xi_ + options_.tolerance_mm) return;
  support_.push_back(start);
  solve(40 * kRounds);
  // The trust region ends small; started afresh from the result it often goes a little further.
  for (int polish = 0; polish < 8; ++polish) {
    const double before = xi_;
    solve(40 * kRounds);
    if (!(xi_ < before - 1e-12)) break;
  }
}

namespace {

/// The linearised minimax step: max w - eps sum(u + v) subject to g_k . (u - v) + w <= b_k,
/// 0 <= u_i <= cap_up_i, 0 <= v_i <= cap_down_i, w >= 0, for b >= 0 (so the origin is a feasible start), by a dense
/// tableau simplex with Bland's rule (13 variables, a few dozen rows). The small price on the
/// step keeps the directions the constraints leave free (a short straight support set turns
/// freely about itself) where they are, instead of at a corner of the trust region.
/// Returns the step u - v and w.
std::pair<Eigen::Matrix<double, 6, 1>, double> linear_minimax_step(
    const std::vector<Eigen::Matrix<double, 6, 1>>& g, const std::vector<double>& b,
    const Eigen::Matrix<double, 6, 1>& cap_up, const Eigen::Matrix<double, 6, 1>& cap_down) {
  constexpr std::size_t kVars = 13;
  constexpr double kStepPrice = 1e-7;
  const std::size_t m = g.size() + 12, cols = kVars + m + 1;  // variables, slacks, right-hand side
  std::vector<double> t((m + 1) * cols, 0.0);
  auto at = [&](std::size_t r, std::size_t c) -> double& { return t[r * cols + c]; };
  for (std::size_t r = 0; r < g.size(); ++r) {
    for (std::size_t i = 0; i < 6; ++i) {
      at(r, i) = g[r][static_cast<Eigen::Index>(i)];
      at(r, 6 + i) = -g[r][static_cast<Eigen::Index>(i)];
    }
    at(r, 12) = 1;
    at(r, kVars + r) = 1;
    at(r, cols - 1) = b[r];
  }
  for (std::size_t i = 0; i < 12; ++i) {  // u_i, v_i <= their caps
    const std::size_t r = g.size() + i;
    at(r, i) = 1;
    at(r, kVars + r) = 1;
    at(r, cols - 1) = std::max(0.0, i < 6 ? cap_up[static_cast<Eigen::Index>(i)] : cap_down[static_cast<Eigen::Index>(i - 6)]);
  }
  for (std::size_t i = 0; i < 12; ++i) at(m, i) = kStepPrice;  // objective row: -(price)
  at(m, 12) = -1;
  std::vector<std::size_t> basis(m);
  for (std::size_t r = 0; r < m; ++r) basis[r] = kVars + r;
  for (int iteration = 0; iteration < 1000; ++iteration) {
    std::size_t enter = cols;
    for (std::size_t c = 0; c + 1 < cols; ++c) {
      if (at(m, c) < -1e-14) {
        enter = c;
        break;
      }
    }
    if (enter == cols) break;  // optimal
    std::size_t leave = m;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t r = 0; r < m; ++r) {
      if (at(r, enter) > 1e-14) {
        const double ratio = at(r, cols - 1) / at(r, enter);
        if (ratio < best - 1e-15 || (ratio <= best + 1e-15 && leave < m && basis[r] < basis[leave])) {
          best = ratio;
          leave = r;
        }
      }
    }
    if (leave == m) break;  // unbounded: cannot happen, every variable is capped
    const double pivot = at(leave, enter);
    for (std::size_t c = 0; c < cols; ++c) at(leave, c) /= pivot;
    for (std::size_t r = 0; r <= m; ++r) {
      if (r == leave || at(r, enter) == 0) continue;
      const double f = at(r, enter);
      for (std::size_t c = 0; c < cols; ++c) at(r, c) -= f * at(leave, c);
    }
    basis[leave] = enter;
  }
  Eigen::Matrix<double, 6, 1> step = Eigen::Matrix<double, 6, 1>::Zero();
  double w = 0;
  for (std::size_t r = 0; r < m; ++r) {
    const double v = at(r, cols - 1);
    if (basis[r] < 6) step[static_cast<Eigen::Index>(basis[r])] += v;
    else if (basis[r] < 12) step[static_cast<Eigen::Index>(basis[r] - 6)] -= v;
    else if (basis[r] == 12) w = v;
  }
  return {step, w};
}

/// One Newton step on the optimality conditions of min z s.t. d_k(x) <= z with the constraints
/// `active` held as equalities: sum lambda_k g_k = 0, sum lambda_k = 1, d_k + g_k dx = z + dz.
/// The Hessian of a distance |r + J dx| is J^T (I - n n^T) J / d. Returns false where the
/// system is singular; a constraint whose multiplier comes out negative is not active and is
/// dropped.
bool kkt_step(std::vector<const MinimumZone::Linear*> active, double f, Eigen::Matrix<double, 6, 1>& dx) {
  while (!active.empty()) {
    const auto a = static_cast<Eigen::Index>(active.size());
    Eigen::MatrixXd gt(6, a);
    for (Eigen::Index k = 0; k < a; ++k) gt.col(k) = active[static_cast<std::size_t>(k)]->g;
    // Multipliers of the current point: least |G^T lambda| with sum lambda = 1.
    Eigen::MatrixXd m0 = Eigen::MatrixXd::Zero(a + 1, a + 1);
    m0.topLeftCorner(a, a) = gt.transpose() * gt + 1e-12 * Eigen::MatrixXd::Identity(a, a);
    m0.block(0, a, a, 1).setOnes();
    m0.block(a, 0, 1, a).setOnes();
    Eigen::VectorXd rhs0 = Eigen::VectorXd::Zero(a + 1);
    rhs0[a] = 1;
    Eigen::VectorXd lambda = m0.fullPivLu().solve(rhs0).head(a).cwiseMax(0.0);
    if (!(lambda.sum() > 0)) return false;
    lambda /= lambda.sum();
    Eigen::Matrix<double, 6, 6> h = 1e-9 * Eigen::Matrix<double, 6, 6>::Identity();
    for (Eigen::Index k = 0; k < a; ++k) {
      const MinimumZone::Linear& l = *active[static_cast<std::size_t>(k)];
      const Eigen::Vector3d n = l.r / l.d;
      h += lambda[k] * (l.j.transpose() * (Eigen::Matrix3d::Identity() - n * n.transpose()) * l.j) / l.d;
    }
    const Eigen::Index size = 7 + a;
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(size, size);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(size);
    kkt.topLeftCorner(6, 6) = h;
    kkt.block(0, 7, 6, a) = gt;
    kkt.block(6, 7, 1, a).setOnes();
    rhs[6] = 1;
    for (Eigen::Index k = 0; k < a; ++k) {
      kkt.block(7 + k, 0, 1, 6) = gt.col(k).transpose();
      kkt(7 + k, 6) = -1;
      rhs[7 + k] = f - active[static_cast<std::size_t>(k)]->d;
    }
    const Eigen::VectorXd sol = kkt.fullPivLu().solve(rhs);
    if (!sol.allFinite() || (kkt * sol - rhs).norm() > 1e-9 * (1 + rhs.norm())) return false;
    Eigen::Index most_negative = 0;
    if (sol.tail(a).minCoeff(&most_negative) >= 0) {
      dx = sol.head<6>();
      return true;
    }
    active.erase(active.begin() + most_negative);  // not active: its multiplier says so
  }
  return false;
}

}  // namespace

void MinimumZone::minimax(const std::vector<std::size_t>& set, std::array<double, 6>& x, double& z) {
  double radius = std::max(1e-3, 4 * z);  // trust region, in the solver's units (mm)
  std::vector<Linear> lin(set.size());
  std::vector<Eigen::Matrix<double, 6, 1>> g(set.size());
  std::vector<double> rhs(set.size());
  // A trial point's feet are kept apart and taken over only with the point: feet followed to a
  // rejected point and back can settle on another, farther branch and undo the descent.
  std::vector<Foot> feet_next(set.size()), feet_newton(set.size());
  auto worst = [&](const std::array<double, 6>& at, std::vector<Foot>& feet) {
    return worst_on_branch(set, pose(at.data()), feet);
  };
  auto moved = [&](const Eigen::Matrix<double, 6, 1>& step) {
    std::array<double, 6> next = x;
    for (std::size_t i = 0; i < 6; ++i) next[i] += step[static_cast<Eigen::Index>(i)];
    return next;
  };
  for (int it = 0; it < 200 && radius > 1e-10; ++it) {
    double f = 0;
    const Pose o = pose(x.data());
    for (std::size_t k = 0; k < set.size(); ++k) {
      lin[k] = linearise(samples_[set[k]], o);
      g[k] = lin[k].g;
      f = std::max(f, lin[k].d);
    }
    // Linearised: min z' s.t. d_k + g_k . delta <= z', |delta_i| <= radius, with z' = shift - w
    // and shift large enough that every right-hand side is >= 0.
    double shift = 0;
    for (std::size_t k = 0; k < set.size(); ++k) shift = std::max(shift, lin[k].d + g[k].lpNorm<1>() * radius);
    for (std::size_t k = 0; k < set.size(); ++k) rhs[k] = shift - lin[k].d;
    // The trust region, within the rotation bound.
    Eigen::Matrix<double, 6, 1> up = Eigen::Matrix<double, 6, 1>::Constant(radius), down = up;
    for (Eigen::Index i = 0; i < 3; ++i) {
      up[i] = std::min(radius, rotation_bound_ - x[static_cast<std::size_t>(i)]);
      down[i] = std::min(radius, rotation_bound_ + x[static_cast<std::size_t>(i)]);
    }
    const auto [step, w] = linear_minimax_step(g, rhs, up, down);
    const double predicted = shift - w;
    if (f - predicted <= 1e-11) break;  // no linear decrease left worth having
    std::array<double, 6> next = moved(step);
    double f_next = worst(next, feet_next);
    // The constraints the linear step holds tight are the active set's guess: a Newton step on
    // them converges fast where fewer than seven are active (not a vertex of the linear model).
    if (f > 1e-9) {
      std::vector<const Linear*> active;
      for (std::size_t k = 0; k < set.size(); ++k) {
        if (lin[k].d + g[k].dot(step) >= predicted - 1e-12 * (1 + f)) active.push_back(&lin[k]);
      }
      Eigen::Matrix<double, 6, 1> dx;
      if (kkt_step(active, f, dx) && dx.lpNorm<Eigen::Infinity>() <= radius && within_bound(moved(dx))) {
        const std::array<double, 6> newton = moved(dx);
        const double f_newton = worst(newton, feet_newton);
        if (f_newton < f_next) {
          next = newton;
          f_next = f_newton;
          feet_next.swap(feet_newton);
        }
      }
    }
    const double rho = (f - f_next) / (f - predicted);
    if (rho > 0) {
      x = next;
      take_feet(set, feet_next);
    }
    radius = rho > 0.75 ? 2 * radius : (rho < 0.25 ? radius / 4 : radius);
  }
  z = worst(x, feet_next);
}

void MinimumZone::take_feet(const std::vector<std::size_t>& set, const std::vector<Foot>& feet) {
  for (std::size_t k = 0; k < set.size(); ++k) samples_[set[k]].foot = feet[k];
}

double MinimumZone::worst_on_branch(const std::vector<std::size_t>& set, const Pose& o, std::vector<Foot>& feet) const {
  double f = 0;
  for (std::size_t k = 0; k < set.size(); ++k) {
    Sample s = samples_[set[k]];
    f = std::max(f, evaluate(s, o, Search::kBranch));
    feet[k] = s.foot;
  }
  return f;
}

void MinimumZone::least_squares(const std::vector<std::size_t>& set, std::array<double, 6>& x) {
  // Levenberg-Marquardt on sum |M c_j - p_j|^2 with the residuals in the curve's normal plane
  // (rank 2 per sample: fast where M can put the curve through every point, and the damping
  // holds the directions a few samples leave free).
  std::vector<Foot> feet(set.size());
  auto cost_at = [&](const std::array<double, 6>& at) {
    const Pose o = pose(at.data());
    double c = 0;
    for (std::size_t k = 0; k < set.size(); ++k) {
      Sample s = samples_[set[k]];
      c += std::pow(evaluate(s, o, Search::kBranch), 2);
      feet[k] = s.foot;
    }
    return c;
  };
  double cost = cost_at(x), damping = 1e-6;
  for (int it = 0; it < 30 && cost > 1e-26 && damping < 1e6; ++it) {
    Eigen::Matrix<double, 6, 6> jtj = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> jtr = Eigen::Matrix<double, 6, 1>::Zero();
    const Pose o = pose(x.data());
    for (std::size_t j : set) {
      const Linear l = linearise(samples_[j], o);
      jtj += l.j.transpose() * l.j;
      jtr += l.j.transpose() * l.r;
    }
    Eigen::Matrix<double, 6, 6> a = jtj;
    a.diagonal() += Eigen::Matrix<double, 6, 1>::Constant(1e-15 + damping * jtj.diagonal().maxCoeff());
    const Eigen::Matrix<double, 6, 1> step = a.ldlt().solve(-jtr);
    std::array<double, 6> next = x;
    for (std::size_t i = 0; i < 6; ++i) next[i] += step[static_cast<Eigen::Index>(i)];
    for (std::size_t i = 0; i < 3; ++i) next[i] = std::clamp(next[i], -rotation_bound_, rotation_bound_);
    const double next_cost = cost_at(next);
    if (next_cost < cost) {
      x = next;
      cost = next_cost;
      take_feet(set, feet);
      damping = std::max(1e-9, damping / 10);
    } else {
      damping *= 10;
    }
  }
}

Vec3 MinimumZone::ideal_point(const Sample& s) const {
  return options_.matching == Matching::kPaper ? s.pair : s.foot.point;
}

MinimumZone::Block MinimumZone::make_block(std::size_t first, const Pose& reference) {
  // Any point of the curve bounds a sample's distance: its present matched point does.
  Block b;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (std::size_t j = first; j < first + kBlock; ++j) {
    Sample& s = samples_[j];
    const Vec3 c = ideal_point(s);
    s.reference = (placed(reference, c) - s.p).norm();
    b.reference = std::max(b.reference, s.reference);
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  b.center = (lo + hi) / 2;
  b.radius = (hi - lo).norm() / 2;
  for (std::size_t k = 0; k < kBlock; ++k) b.order[k] = static_cast<std::uint8_t>(k);
  std::sort(b.order.begin(), b.order.end(), [&](std::uint8_t u, std::uint8_t v) {
    return samples_[first + u].reference > samples_[first + v].reference;
  });
  return b;
}

std::vector<std::pair<double, std::size_t>> MinimumZone::verify(const std::array<double, 6>& x, double z) {
  // d_j(x) <= |M_x c_j - p_j| <= reference_j + |(M_x - M_ref) c_j| for the point c_j a sample's
  // reference distance was taken to, and c_j lies in its block's sphere: so a whole block is
  // settled by one product unless it lies near the zone's edge. A sample of such a block is
  // bounded by its distance to its last matched point moved by M, and only then computed.
  const Pose o = pose(x.data()), r = pose(reference_x_.data());
  const Vec3 c0 = path_.center();
  const Eigen::Matrix3d dr = o.r - r.r;
  const Vec3 dt = o.t - r.t;
  const double dr_norm = dr.norm(), edge = z + options_.tolerance_mm;
  // The groups, the blocks after them and the samples after those are verified in parallel
  // (each sample's foot is its own), each unit's findings kept apart and joined in order: the
  // same result for any number of threads.
  const std::size_t grouped = groups_.size(), units = grouped + 2;
  std::vector<std::vector<std::pair<double, std::size_t>>> found(units);
  std::vector<std::size_t> checked(units, 0);
  auto check = [&](std::size_t unit, std::size_t j, double motion) {
    Sample& s = samples_[j];
    if (s.reference + motion <= edge) return;
    ++checked[unit];
    if ((placed(o, ideal_point(s)) - s.p).norm() <= edge) return;
    const double d = evaluate(s, o);
    if (d > edge) found[unit].emplace_back(d, j);
  };
  auto motion_of = [&](const Vec3& center, double radius) { return (dr * (center - c0) + dt).norm() + dr_norm * radius; };
  auto check_block = [&](std::size_t unit, std::size_t b) {
    const Block& k = blocks_[b];
    const double motion = motion_of(k.center, k.radius);
    if (k.reference + motion <= edge) return;
    for (const std::uint8_t i : k.order) {  // largest reference first: stop at the first inside
      const std::size_t j = b * kBlock + i;
      if (samples_[j].reference + motion <= edge) break;
      check(unit, j, motion);
    }
  };
  tbb::parallel_for(std::size_t{0}, units, [&](std::size_t g) {
    if (g < grouped) {
      if (groups_[g].reference + motion_of(groups_[g].center, groups_[g].radius) <= edge) return;
      for (std::size_t b = g * kBlock; b < (g + 1) * kBlock; ++b) check_block(g, b);
    } else if (g == grouped) {
      for (std::size_t b = grouped * kBlock; b < blocks_.size(); ++b) check_block(g, b);
    } else {
      for (std::size_t j = blocks_.size() * kBlock; j < samples_.size(); ++j) check(g, j, std::numeric_limits<double>::infinity());
    }
  });
  std::vector<std::pair<double, std::size_t>> outside;
  checked_ = 0;
  for (std::size_t g = 0; g < units; ++g) {
    outside.insert(outside.end(), found[g].begin(), found[g].end());
    checked_ += checked[g];
  }
  return outside;
}

MinimumZone::Block MinimumZone::make_group(std::size_t first) const {
  Block g;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (std::size_t b = first; b < first + kBlock; ++b) {
    g.reference = std::max(g.reference, blocks_[b].reference);
    lo = lo.cwiseMin(blocks_[b].center);
    hi = hi.cwiseMax(blocks_[b].center);
  }
  g.center = (lo + hi) / 2;
  for (std::size_t b = first; b < first + kBlock; ++b) {
    g.radius = std::max(g.radius, (blocks_[b].center - g.center).norm() + blocks_[b].radius);
  }
  return g;
}

void MinimumZone::add_block(const Pose& reference) {
  blocks_.push_back(make_block(kBlock * blocks_.size(), reference));
  if (blocks_.size() % kBlock == 0) groups_.push_back(make_group(blocks_.size() - kBlock));
}

void MinimumZone::refresh_reference() {
  reference_x_ = x_;
  const Pose o = pose(reference_x_.data());
  const std::size_t n = blocks_.size();
  blocks_.clear();
  groups_.clear();
  while (blocks_.size() < n) add_block(o);
}

void MinimumZone::solve(int rounds) {
  std::vector<std::size_t> set = support_;
  auto worst = [&](const std::array<double, 6>& x) {
    double z = 0;
    const Pose o = pose(x.data());
    for (std::size_t j : set) z = std::max(z, evaluate(samples_[j], o));
    return z;
  };
  for (int round = 0; round < rounds; ++round) {
    ++resolves_;
    // While the zone is (nearly) empty or the support set small, a transform can put the curve
    // through every support point and the minimax problem is degenerate: a least-squares fit
    // of the support set starts it better. Otherwise the last M is the start.
    std::array<double, 6> x = x_;
    double z = worst(x_);
    if (xi_ < 1e-6 || set.size() < 7) {
      std::array<double, 6> ls = x_;
      least_squares(set, ls);
      if (const double z_ls = worst(ls); z_ls < z) {
        x = ls;
        z = z_ls;
      }
    }
    // Then min over x of max_j d_j(x) on the support set (linear steps in a trust region,
    // Newton steps on the active set).
    const std::array<double, 6> start = x;
    const double z_start = z;
    minimax(set, x, z);
    z = worst(x);  // the optimisation follows each sample's branch; the zone is the whole path's
    if (z > z_start) {  // a branch the optimisation followed away from the whole path's nearest
      x = start;
      z = z_start;
    }
    std::vector<std::pair<double, std::size_t>> outside = verify(x, z);
    x_ = x;
    if (outside.empty()) {
      xi_ = z;
      // The new support: the samples on the zone's boundary (the largest distances; evaluated
      // once more, from the feet the verification left).
      std::vector<std::pair<double, std::size_t>> active;
      const Pose o = pose(x.data());
      for (std::size_t j : set) active.emplace_back(evaluate(samples_[j], o), j);
      std::sort(active.rbegin(), active.rend());
      support_.clear();
      for (const auto& [d, j] : active) {
        if (support_.size() < options_.max_support && d >= z - 1e-6 * std::max(1.0, z)) support_.push_back(j);
      }
      // Many samples looked at one by one: the reference is stale.
      if (checked_ > samples_.size() / 8 + kBlock) refresh_reference();
      return;
    }
    std::sort(outside.rbegin(), outside.rend());
    for (std::size_t k = 0; k < std::min<std::size_t>(4, outside.size()); ++k) set.push_back(outside[k].second);
  }
  // Not settled in `rounds` (not seen): keep the last M with its true zone.
  xi_ = 0;
  const Pose o = pose(x_.data());
  for (Sample& s : samples_) xi_ = std::max(xi_, evaluate(s, o));
}

}  // namespace ndcomp::est
