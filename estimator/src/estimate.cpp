#include "ndcomp/estimator/estimate.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "ndcomp/core/options.hpp"
#include "ndcomp/core/text.hpp"
#include "ndcomp/core/units.hpp"

namespace ndcomp::est {

Foot own_branch(const IdealPath& ideal, const Vec3& q, const Foot& nearest, const Foot& previous) {
  const Foot branch = ideal.follow(q, previous);
  // Lost the branch (Newton jumped): far off compared with the nearest point.
  return branch.distance > 2 * nearest.distance + 0.05 ? nearest : branch;
}

std::vector<Deviation> deviations(const IdealPath& ideal, const std::vector<Vec3>& actual, const RigidTransform& m) {
  const Eigen::Matrix3d rot = m.rotation();
  const std::size_t n = actual.size();
  std::vector<Vec3> q(n);
  std::vector<Foot> nearest(n);
  // The nearest points, the costly part, in parallel; the branch, which goes from sample to
  // sample, after them.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
    FootTracker foot(ideal);
    for (std::size_t k = r.begin(); k < r.end(); ++k) {
      q[k] = rot.transpose() * (actual[k] - m.t);
      nearest[k] = foot(q[k]);
    }
  });
  std::vector<Deviation> out(n);
  Foot branch;
  for (std::size_t k = 0; k < n; ++k) {
    branch = k == 0 ? nearest[k] : own_branch(ideal, q[k], nearest[k], branch);
    out[k] = {rot * branch.point + m.t - actual[k], branch};
  }
  return out;
}

namespace {

/// The feet of a sample: the nearest point of C to M^-1 P_a, and of the untransformed C to P_a.
struct Feet {
  Foot placed, classic;
};
/// Of consecutive samples: each foot tracked from the sample before's.
struct FeetTracker {
  FootTracker placed, classic;
  explicit FeetTracker(const IdealPath& ideal) : placed(ideal), classic(ideal) {}
  Feet operator()(const Vec3& pa, const RigidTransform& m) {
    return {placed(m.rotation().transpose() * (pa - m.t)), classic(pa)};
  }
};

/// The errors of sample k under transform m, zone xi (all but the classical estimators), from
/// its feet. `branch` follows the samples' own branch of the path: where another branch is about
/// as near (a crossing), the tool axis is compared with the ideal one of the branch the tool is on.
SampleError errors_under(const IdealPath& ideal, const ToolSamples& s, std::size_t k, const RigidTransform& m,
                         double xi, const Feet& feet, Foot& branch) {
  SampleError r;
  r.m = m;
  r.xi = xi;
  const Eigen::Matrix3d rot = m.rotation();
  const Vec3& pa = s.actual[k];
  const Vec3 q = rot.transpose() * (pa - m.t);  // P_a in the ideal path's frame
  const Foot& f = feet.placed;
  r.e = rot * f.point + m.t - pa;
  r.nd = r.e.norm();
  branch = k == 0 ? f : own_branch(ideal, q, f, branch);
  if (!s.actual_axis.empty()) {
    r.orientation_rad = angle_between(s.actual_axis[k], rot * ideal.axis(branch.piece, branch.u));
  }
  const Foot& c = feet.classic;
  r.classic = c.distance;
  r.classic_e = c.point - pa;
  r.foot = f;
  return r;
}

/// The classical estimators of sample k: its neighbours are the command points one tracking
/// error (at least 1 um) before and after it along the command path, so that the arc through
/// them is not dominated by the rounding of close points.
void classical_estimates(const ToolSamples& s, const std::vector<double>& along, std::size_t k, SampleError& r) {
  const Vec3& pc = s.command[k];
  const Vec3& pa = s.actual[k];
  const double h = std::max(1e-3, (pa - pc).norm());
  const auto first = along.begin();
  const auto after_it = std::lower_bound(first + static_cast<std::ptrdiff_t>(k), along.end(), along[k] + h);
  const auto before_end = std::upper_bound(first, first + static_cast<std::ptrdiff_t>(k), along[k] - h);
  const bool has_after = after_it != along.end(), has_before = before_end != first;
  if (!has_after && !has_before) {
    r.tangent_estimate = r.arc_estimate = (pa - pc).norm();
    return;
  }
  const Vec3& before = has_before ? s.command[static_cast<std::size_t>(before_end - first) - 1] : pc;
  const Vec3& after = has_after ? s.command[static_cast<std::size_t>(after_it - first)] : pc;
  r.tangent_estimate = tangent_estimate(before, pc, after, pa);
  r.arc_estimate = has_before && has_after ? arc_estimate(before, pc, after, pa) : r.tangent_estimate;
}

/// A placement's zone over samples 0..t holds samples 0..tau for every tau <= t: where a later
/// sample's zone is narrower (a re-solve found a better optimum than an earlier one, or the
/// earlier one was taken within the accuracy), the earlier samples take it. xi becomes
/// non-decreasing, and never wider than before.
void least_zones_after(std::vector<double>& xi, std::vector<std::uint32_t>& placement) {
  for (std::size_t k = xi.size(); k-- > 1;) {
    if (xi[k] < xi[k - 1]) {
      xi[k - 1] = xi[k];
      placement[k - 1] = placement[k];
    }
  }
}

}  // namespace

double tangent_estimate(const Vec3& before, const Vec3& command, const Vec3& after, const Vec3& actual) {
  const Vec3 error = actual - command, chord = after - before;
  const double length = chord.norm();
  if (length == 0) return error.norm();
  const Vec3 t = chord / length;
  return (error - error.dot(t) * t).norm();
}

double arc_estimate(const Vec3& before, const Vec3& command, const Vec3& after, const Vec3& actual) {
  const Vec3 a = before - command, b = after - command, n = a.cross(b);
  // In line (the sagitta below 1e-9 of the chords): the tangent estimate.
  if (n.norm() <= 1e-9 * a.norm() * b.norm()) return tangent_estimate(before, command, after, actual);
  const Vec3 center = command + (a.squaredNorm() * b - b.squaredNorm() * a).cross(n) / (2 * n.squaredNorm());
  const double radius = (command - center).norm();
  const Vec3 v = actual - center, axis = n.normalized();
  const double height = v.dot(axis);
  const double in_plane = (v - height * axis).norm();
  return std::hypot(in_plane - radius, height);
}

Estimate estimate(const IdealPath& ideal, const ToolSamples& s, const EstimateOptions& options) {
  require_valid(options, "EstimateOptions");
  const std::size_t n = s.actual.size();
  Estimate out;
  out.samples.resize(n);
  MinimumZone zone(ideal, options.zone);
  // Each sample's placement and zone; errors_under them after, for all samples at once.
  std::vector<RigidTransform> placements;
  std::vector<std::uint32_t> placement(n);
  std::vector<double> xi(n);
  if (options.final_only) {
    zone.add_all(s.actual);
    placements.push_back(zone.transform());
    std::fill(xi.begin(), xi.end(), zone.xi());
  } else {
    std::size_t resolves = 0;
    placements.push_back(zone.transform());
    for (std::size_t k = 0; k < n; ++k) {
      if (options.progress && k % 256 == 0) options.progress(k, n);
      zone.add(s.actual[k]);
      if (zone.resolves() != resolves) {
        resolves = zone.resolves();
        placements.push_back(zone.transform());
      }
      placement[k] = static_cast<std::uint32_t>(placements.size() - 1);
      xi[k] = zone.xi();
    }
    least_zones_after(xi, placement);
  }
  // The feet, the costly part, in parallel (each sample's on its own); the branch, which goes
  // from sample to sample, after them.
  std::vector<Feet> feet(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
    FeetTracker feet_of(ideal);
    for (std::size_t k = r.begin(); k < r.end(); ++k) feet[k] = feet_of(s.actual[k], placements[placement[k]]);
  });
  Foot branch;
  for (std::size_t k = 0; k < n; ++k) {
    out.samples[k] = errors_under(ideal, s, k, placements[placement[k]], xi[k], feet[k], branch);
  }
  out.xi = zone.xi();
  out.m = zone.transform();
  out.resolves = zone.resolves();
  out.uncertified = zone.uncertified();
  out.support = zone.support();
  if (s.command.size() == n) {
    std::vector<double> along(n, 0.0);  // cumulative chord length of the command points
    for (std::size_t k = 1; k < n; ++k) along[k] = along[k - 1] + (s.command[k] - s.command[k - 1]).norm();
    for (std::size_t k = 0; k < n; ++k) classical_estimates(s, along, k, out.samples[k]);
  }
  return out;
}

ErrorStats error_stats(const std::vector<SampleError>& samples) {
  ErrorStats st;
  auto add = [](ErrorStats::Extremes& e, double v) {
    e.max = std::max(e.max, v);
    e.rms += v * v;  // the sum of squares until the end
  };
  for (const SampleError& r : samples) {
    add(st.nd, r.nd);
    add(st.classic, r.classic);
    add(st.orientation_rad, r.orientation_rad);
    add(st.tangent, r.tangent_estimate);
    add(st.arc, r.arc_estimate);
  }
  const double n = std::max<double>(1.0, static_cast<double>(samples.size()));
  for (ErrorStats::Extremes* e : {&st.nd, &st.classic, &st.orientation_rad, &st.tangent, &st.arc}) {
    e->rms = std::sqrt(e->rms / n);
  }
  return st;
}

std::string errors_csv_header() {
  return "t,block,nd,ex,ey,ez,orient_err,classic,xi,rx,ry,rz,tx,ty,tz,classic_tangent,classic_arc\n";
}

void append_errors_row(std::string& out, double t, std::uint32_t block, const SampleError& e) {
  append_fixed(out, t, 6);
  out += ',';
  append_format(out, "{}", block);
  for (const double v : {e.nd, e.e.x(), e.e.y(), e.e.z(), units::rad_to_deg(e.orientation_rad), e.classic, e.xi, e.m.rx,
                         e.m.ry, e.m.rz, e.m.t.x(), e.m.t.y(), e.m.t.z(), e.tangent_estimate, e.arc_estimate}) {
    out += ',';
    append_fixed(out, v, 9);
  }
  out += '\n';
}

Expected<void> require_motion(const ToolSamples& s, const std::string& file) {
  auto reach = [](const std::vector<Vec3>& tips) {
    double r = 0;
    for (const Vec3& p : tips) r = std::max(r, (p - tips.front()).norm());
    return r;
  };
  for (const auto* tips : {&s.actual, &s.command}) {
    if (tips->empty() || reach(*tips) > kStillMm) continue;
    return Error::at(file, {},
                     fmt::format("the {} tool tip does not move in the trace's {} samples (all within {:g} mm "
                                 "of the first): no path to measure",
                                 tips == &s.actual ? "actual" : "command", tips->size(), kStillMm));
  }
  return {};
}

std::optional<std::string> EstimateOptions::invalid() const { return zone.invalid(); }

}  // namespace ndcomp::est
