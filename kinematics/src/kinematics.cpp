// Forward kinematics, its Jacobian and inverse kinematics, all from the chains of a Machine.
#include "ndcomp/kinematics/kinematics.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <unsupported/Eigen/AutoDiff>
#include <vector>

#include "ndcomp/core/options.hpp"
#include "ndcomp/core/units.hpp"

namespace ndcomp::kin {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;

/// Sine and cosine in one call (glibc's GNU sincos; GCC does not always merge sin and cos).
inline void sin_cos(double angle, double& s, double& c) { ::sincos(angle, &s, &c); }
template <typename T>
void sin_cos(const T& angle, T& s, T& c) {
  using std::cos;
  using std::sin;
  s = sin(angle);
  c = cos(angle);
}

/// Turns vector v by angle (cos c, sin s) about principal direction `direction`.
template <typename T>
void turn(Vec3<T>& v, int direction, const T& c, const T& s) {
  static constexpr int kNext[3][2] = {{1, 2}, {2, 0}, {0, 1}};
  const int a = kNext[direction][0], b = kNext[direction][1];
  const T va = v[a], vb = v[b];
  v[a] = va * c - vb * s;
  v[b] = va * s + vb * c;
}

/// The tool tip point and directions (the tool axis) carried through one chain element, as a
/// point and directions given in the element's output frame are expressed in its input frame
/// (forward), or the other way (inverse).
template <typename T, typename... Directions>
void carry(const ChainElement& e, const Eigen::Matrix<T, kAxisCount, 1>& q, bool inverse, Vec3<T>& point,
           Directions&... directions) {
  const T sign(inverse ? -1.0 : 1.0);
  if (e.kind == ChainElement::Kind::kTranslate) {
    if (e.axis < 0)
      point += e.offset.cast<T>() * sign;
    else
      point[e.direction] += q[e.axis] * (e.sign * sign);
    return;
  }
  const T angle = (e.axis < 0 ? T(e.angle_rad) : T(q[e.axis] * e.sign)) * sign;
  T s, c;
  sin_cos(angle, s, c);
  turn(point, e.direction, c, s);
  (turn(directions, e.direction, c, s), ...);
}

/// P_w = T_bw^-1 T_bT (0, 0, -L), axis = R_bw^T R_bT e_z: the tool-frame point and axis go
/// through the tool chain backwards (into the base frame), then through the workpiece chain's
/// inverses (into the workpiece frame). Vectors only, no matrices: two rotations per rotary
/// axis and an addition per linear axis.
template <typename T>
void forward_t(const Machine& m, const Eigen::Matrix<T, kAxisCount, 1>& q, Vec3<T>& tip, Vec3<T>& axis,
               double tool_length_mm) {
  tip = Vec3<T>(T(0), T(0), T(-tool_length_mm));
  axis = Vec3<T>(T(0), T(0), T(1));
  for (auto it = m.tool_chain.rbegin(); it != m.tool_chain.rend(); ++it) carry(*it, q, false, tip, axis);
  for (const ChainElement& e : m.workpiece_chain) carry(e, q, true, tip, axis);
}

/// Rotation about unit axis u by angle.
Eigen::Matrix3d rotation(const Eigen::Vector3d& u, double angle) {
  return Eigen::AngleAxisd(angle, u).toRotationMatrix();
}

/// An angle with its cosine and sine.
struct Turn {
  double angle = 0, c = 1, s = 0;
  static Turn of(double angle) { return {angle, std::cos(angle), std::sin(angle)}; }
  /// The angle of (x, y), which need not be unit.
  static Turn at(double x, double y) {
    const double r = std::sqrt(x * x + y * y);
    return r == 0 ? Turn{} : Turn{std::atan2(y, x), x / r, y / r};
  }
  Turn operator-() const { return {-angle, c, -s}; }
  Turn operator-(const Turn& b) const { return {angle - b.angle, c * b.c + s * b.s, s * b.c - c * b.s}; }
};

/// The turn about unit axis u that takes a into b (both projected on the plane across u).
Turn turn_angle(const Eigen::Vector3d& u, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d pa = a - u * u.dot(a), pb = b - u * u.dot(b);
  return Turn::at(pa.dot(pb), u.dot(pa.cross(pb)));
}

}  // namespace

RotaryProduct rotary_product(const Machine& m) {
  // w = R_bw^T R_bT e_z: the workpiece chain's rotations reversed and transposed, then the tool
  // chain's; fixed rotations between the two joints fold into M0, M1, M2.
  std::array<Eigen::Matrix3d, 3> between;
  between.fill(Eigen::Matrix3d::Identity());
  std::array<Eigen::Vector3d, 2> axis;
  std::array<double, 2> sign{1, 1};
  std::array<int, 2> joint{-1, -1};
  int found = 0;
  auto add = [&](const ChainElement& e, double s) {
    Eigen::Vector3d unit = Eigen::Vector3d::Zero();
    unit[e.direction] = 1.0;
    if (e.axis < 0) {
      between[found] = between[found] * rotation(unit, s * e.angle_rad);
    } else if (found < 2) {
      axis[found] = unit;
      sign[found] = s;
      joint[found] = e.axis;
      ++found;
    }
  };
  for (auto it = m.workpiece_chain.rbegin(); it != m.workpiece_chain.rend(); ++it) {
    if (it->kind == ChainElement::Kind::kRotate) add(*it, -it->sign);
  }
  for (const ChainElement& e : m.tool_chain) {
    if (e.kind == ChainElement::Kind::kRotate) add(e, e.sign);
  }
  RotaryProduct r;
  if (found < 2) return r;  // not a five-axis machine: the reader refuses it
  // w = M0 Rot(e1, f1) M1 Rot(e2, f2) M2 e_z = M0 Rot(e1, f1) Rot(M1 e2, f2) M1 M2 e_z
  r.m0t = between[0].transpose();
  r.u1 = axis[0];
  r.u2 = between[1] * axis[1];
  r.v = between[1] * between[2] * Eigen::Vector3d::UnitZ();
  r.s1 = sign[0];
  r.s2 = sign[1];
  r.j1 = joint[0];
  r.j2 = joint[1];
  const double k = r.u1.dot(r.u2);
  const double n = std::sqrt(std::max(0.0, 1 - k * k));
  if (n > 1e-12) {  // parallel rotary axes cannot orient a tool: the reader's tests catch it
    r.e1a = (r.u2 - k * r.u1) / n;
    r.e1b = r.u1.cross(r.u2) / n;
    r.e2a = (r.u1 - k * r.u2) / n;
    r.e2b = -r.e1b;
    r.v_angle = std::atan2(r.v.dot(r.e2b), r.v.dot(r.e2a));
    sin_cos(r.v_angle, r.v_sin, r.v_cos);
  }
  return r;
}

namespace {

/// The value theta + 2 pi k nearest `previous` that the axis' limits allow, if any.
std::optional<double> nearest_turn(double theta, double previous, const AxisLimits& l, bool check) {
  // Whole turns by truncation of +-0.5 (std::round is a library call on baseline x86-64).
  const double turns = (previous - theta) * (1.0 / kTwoPi);
  if (!(std::fabs(turns) < 1e15)) return std::nullopt;  // NaN or beyond any machine's travel
  const auto k = static_cast<double>(static_cast<long long>(turns + (turns >= 0 ? 0.5 : -0.5)));
  const double near = theta + k * kTwoPi;
  if (l.continuous || !check) return near;
  std::optional<double> best;
  for (double c : {near, near - kTwoPi, near + kTwoPi}) {
    if (c < l.min - 1e-12 || c > l.max + 1e-12) continue;
    if (!best || std::fabs(c - previous) < std::fabs(*best - previous)) best = c;
  }
  return best;
}

std::string degrees(double rad) { return fmt::format("{:.4f}", units::rad_to_deg(rad)); }

}  // namespace

ToolPose forward(const Machine& m, const JointVector& q) { return forward(m, q, m.tool_length_mm); }

ToolPose forward(const Machine& m, const JointVector& q, double tool_length_mm) {
  ToolPose p;
  forward_t<double>(m, q, p.tip, p.axis, tool_length_mm);
  return p;
}

double z_away_sign(const Machine& m) {
  const JointVector q = JointVector::Zero();
  const Eigen::Matrix<double, 6, kAxisCount> j = jacobian(m, q);
  const double along = j.block<3, 1>(0, kZ).dot(forward(m, q).axis);  // the tip's motion towards the spindle
  return along < 0 ? -1.0 : 1.0;
}

Reach reach(const Machine& m) {
  Reach r;
  const auto [first, second] = m.rotary_axes;
  for (const int a : {first, second}) {
    if (a >= 0 && !m.limits[a].continuous) r.rotary_pose[a] = std::clamp(0.0, m.limits[a].min, m.limits[a].max);
  }
  r.tip_min.setConstant(INFINITY);
  r.tip_max.setConstant(-INFINITY);
  for (int corner = 0; corner < 8; ++corner) {
    JointVector q = r.rotary_pose;
    for (int i = kX; i <= kZ; ++i) {
      if (m.has_axis[i]) q[i] = (corner >> i) & 1 ? m.limits[i].max : m.limits[i].min;
    }
    const Eigen::Vector3d tip = forward(m, q).tip;
    r.tip_min = r.tip_min.cwiseMin(tip);
    r.tip_max = r.tip_max.cwiseMax(tip);
  }
  // Every degree of each rotary axis' range, its limits included.
  auto angles = [&](int a) {
    std::vector<double> out{0.0};
    if (a < 0) return out;
    const AxisLimits& l = m.limits[a];
    const double lo = l.continuous ? -std::numbers::pi : l.min, hi = l.continuous ? std::numbers::pi : l.max;
    const int steps = std::max(1, static_cast<int>(std::ceil(units::rad_to_deg(hi - lo))));
    out.clear();
    for (int k = 0; k <= steps; ++k) out.push_back(lo + (hi - lo) * k / steps);
    return out;
  };
  for (const double f1 : angles(first)) {
    for (const double f2 : angles(second)) {
      JointVector q = JointVector::Zero();
      if (first >= 0) q[first] = f1;
      if (second >= 0) q[second] = f2;
      const double z = std::clamp(forward(m, q).axis.z(), -1.0, 1.0);
      r.largest_tilt_rad = std::max(r.largest_tilt_rad, std::acos(z));
    }
  }
  return r;
}

JointVector with_tip(const Machine& m, JointVector q, const Eigen::Vector3d& tip, double tool_length_mm) {
  // The tip is affine in the linear axes with the rotary ones held, so one step of the tip's
  // Jacobian by them is exact. The interpolator calls this at every sample under RTCP: the
  // Jacobian's columns are carried through the chains beside the tip, as directions that a
  // translation of their axis starts (a fifth of the cost of the chain's derivatives).
  Eigen::Vector3d at(0, 0, -tool_length_mm);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 3> column{zero, zero, zero};  // by X, Y, Z; zero: an axis it lacks
  auto carry_all = [&](const ChainElement& e, bool inverse) {
    if (e.kind == ChainElement::Kind::kTranslate && e.axis >= kX && e.axis <= kZ) {
      column[e.axis][e.direction] += e.sign * (inverse ? -1.0 : 1.0);  // the axis' own step
    }
    carry(e, q, inverse, at, column[0], column[1], column[2]);
  };
  for (auto it = m.tool_chain.rbegin(); it != m.tool_chain.rend(); ++it) carry_all(*it, false);
  for (const ChainElement& e : m.workpiece_chain) carry_all(e, true);
  Eigen::Matrix3d j;
  j << column[0], column[1], column[2];
  Eigen::Matrix3d inverse;
  bool invertible = false;
  j.computeInverseWithCheck(inverse, invertible);
  q.head<3>() += invertible ? Eigen::Vector3d(inverse * (tip - at))
                            : Eigen::Vector3d(j.completeOrthogonalDecomposition().solve(tip - at));
  return q;
}

Eigen::Matrix<double, 6, kAxisCount> jacobian(const Machine& m, const JointVector& q) {
  using Derivatives = Eigen::Matrix<double, kAxisCount, 1>;
  using Dual = Eigen::AutoDiffScalar<Derivatives>;
  Eigen::Matrix<Dual, kAxisCount, 1> qd;
  for (int i = 0; i < kAxisCount; ++i) qd[i] = Dual(q[i], kAxisCount, i);
  Vec3<Dual> tip, axis;
  forward_t<Dual>(m, qd, tip, axis, m.tool_length_mm);
  Eigen::Matrix<double, 6, kAxisCount> j;
  for (int r = 0; r < 3; ++r) {
    j.row(r) = tip[r].derivatives().transpose();
    j.row(3 + r) = axis[r].derivatives().transpose();
  }
  for (int i = 0; i < kAxisCount; ++i) {
    if (!m.has_axis[i]) j.col(i).setZero();
  }
  return j;
}

Expected<InverseSolution> inverse(const Machine& m, const ToolPose& target, const JointVector& previous,
                                  const InverseOptions& options) {
  require_valid(options, "InverseOptions");
  if (!target.tip.allFinite() || !target.axis.allFinite() || !previous.allFinite()) {
    return Error{"tool pose or previous pose has a non-finite coordinate"};
  }
  const double norm = target.axis.norm();
  if (!(std::fabs(norm - 1.0) < 1e-6)) {
    return Error{fmt::format("tool axis ({:.6f}, {:.6f}, {:.6f}) is not a unit vector (length {:.6f})", target.axis.x(),
                             target.axis.y(), target.axis.z(), norm)};
  }
  // Orientation: p = Rot(u1, f1) Rot(u2, f2) v (Paden-Kahan subproblem 2), angles q = s * f.
  const RotaryProduct& rm = m.rotary;
  const Eigen::Vector3d p = rm.m0t * (target.axis / norm);
  const Eigen::Vector3d &u1 = rm.u1, &u2 = rm.u2, &v = rm.v;
  InverseSolution best;
  best.q = previous;
  struct Candidate {
    Turn f1, f2;
  };
  std::array<Candidate, 2> candidates{};
  int count = 0;
  const double prev_f1 = previous[rm.j1] / rm.s1, prev_f2 = previous[rm.j2] / rm.s2;
  if (p.cross(u1).norm() < options.singular_tolerance_rad) {
    // The first rotary axis turns the tool axis about itself: undetermined, keep it.
    const Eigen::Vector3d c = rotation(u1, -prev_f1) * p;
    candidates[count++] = {Turn::of(prev_f1), turn_angle(u2, v, c)};
    best.singular = true;
  } else if (v.cross(u2).norm() < options.singular_tolerance_rad) {
    const Eigen::Vector3d c = rotation(u2, prev_f2) * v;
    candidates[count++] = {turn_angle(u1, c, p), Turn::of(prev_f2)};
    best.singular = true;
  } else {
    const double k = u1.dot(u2);
    const double den = k * k - 1;
    const double alpha = (k * u2.dot(v) - u1.dot(p)) / den;
    const double beta = (k * u1.dot(p) - u2.dot(v)) / den;
    const double g2 = (1.0 - alpha * alpha - beta * beta - 2 * alpha * beta * k) / (1 - k * k);
    if (g2 < -1e-12) {
      return Error{
          fmt::format("tool axis ({:.6f}, {:.6f}, {:.6f}) is out of reach of the rotary axes "
                      "{} and {}",
                      target.axis.x(), target.axis.y(), target.axis.z(), kAxisLetters[rm.j1], kAxisLetters[rm.j2])};
    }
    const double g = std::sqrt(std::max(0.0, g2));
    // c = alpha u1 + beta u2 +- g n: in the planes' bases c is at (beta, +-g) about u1 and at
    // (alpha, -+g) about u2, so three arctangents give both solutions.
    const Turn p_angle = Turn::at(p.dot(rm.e1a), p.dot(rm.e1b));
    const Turn c1 = Turn::at(beta, g), c2 = Turn::at(alpha, g);
    const Turn v_angle{rm.v_angle, rm.v_cos, rm.v_sin};
    candidates[count++] = {p_angle - c1, -c2 - v_angle};
    if (g > 0) candidates[count++] = {p_angle - (-c1), c2 - v_angle};
  }
  std::optional<double> best_cost;
  const Candidate* chosen = nullptr;
  JointVector rejected = previous;
  for (int i = 0; i < count; ++i) {
    JointVector q = previous;
    const double t1 = rm.s1 * candidates[i].f1.angle, t2 = rm.s2 * candidates[i].f2.angle;
    const auto a = nearest_turn(t1, previous[rm.j1], m.limits[rm.j1], options.check_limits);
    const auto b = nearest_turn(t2, previous[rm.j2], m.limits[rm.j2], options.check_limits);
    if (!a || !b) {
      rejected[rm.j1] = a.value_or(t1);
      rejected[rm.j2] = b.value_or(t2);
      continue;
    }
    q[rm.j1] = *a;
    q[rm.j2] = *b;
    const double cost = std::fabs(*a - previous[rm.j1]) + std::fabs(*b - previous[rm.j2]);
    if (!best_cost || cost < *best_cost - 1e-12) {
      best_cost = cost;
      best.q = q;
      chosen = &candidates[i];
    }
  }
  if (!best_cost) {
    const auto why = m.limit_violation(rejected);
    return Error{fmt::format(
        "tool axis ({:.6f}, {:.6f}, {:.6f}) needs {}", target.axis.x(), target.axis.y(), target.axis.z(),
        why.value_or(fmt::format("{} {} deg and {} {} deg, outside the limits", kAxisLetters[rm.j1],
                                 degrees(rejected[rm.j1]), kAxisLetters[rm.j2], degrees(rejected[rm.j2]))))};
  }
  // Position: with the rotary axes known the tip is affine in X Y Z: tip = a + M q_lin. Carry
  // the tip point at q_lin = 0 and each linear axis' unit step through the chains as forward()
  // does, with the joints' cosines and sines from the orientation solution (q = s f + 2 pi k).
  Eigen::Vector3d a(0, 0, -(std::isnan(options.tool_length_mm) ? m.tool_length_mm : options.tool_length_mm));
  std::array<Eigen::Vector3d, 3> step{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  auto pass = [&](const ChainElement& e, double sign) {
    if (e.kind == ChainElement::Kind::kTranslate) {
      if (e.axis < 0)
        a += e.offset * sign;
      else
        step[e.axis][e.direction] += e.sign * sign;
      return;
    }
    double c, sn;
    if (e.axis < 0) {
      sin_cos(e.angle_rad * sign, sn, c);
    } else {
      const bool first = e.axis == rm.j1;
      const Turn& f = first ? chosen->f1 : chosen->f2;
      c = f.c;
      sn = f.s * e.sign * (first ? rm.s1 : rm.s2) * sign;
    }
    turn<double>(a, e.direction, c, sn);
    for (Eigen::Vector3d& unit_step : step) turn<double>(unit_step, e.direction, c, sn);
  };
  for (auto it = m.tool_chain.rbegin(); it != m.tool_chain.rend(); ++it) pass(*it, 1.0);
  for (const ChainElement& e : m.workpiece_chain) pass(e, -1.0);
  Eigen::Matrix3d mm;
  mm << step[0], step[1], step[2];
  best.q.head<3>() = mm.inverse() * (target.tip - a);
  if (options.check_limits) {
    if (const auto why = m.limit_violation(best.q)) {
      return Error{fmt::format("tool tip ({:.4f}, {:.4f}, {:.4f}) mm needs {}", target.tip.x(), target.tip.y(),
                               target.tip.z(), *why)};
    }
  }
  return best;
}

std::optional<std::string> InverseOptions::invalid() const {
  if (!(singular_tolerance_rad > 0 && singular_tolerance_rad < 0.1)) {
    return out_of_range("singular_tolerance_rad", singular_tolerance_rad, "in (0, 0.1)");
  }
  if (!(std::isnan(tool_length_mm) || std::isfinite(tool_length_mm))) {
    return out_of_range("tool_length_mm", tool_length_mm, "finite (or NaN: the machine file's)");
  }
  return std::nullopt;
}

}  // namespace ndcomp::kin
