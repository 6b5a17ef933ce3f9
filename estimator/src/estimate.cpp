#include "ndcomp/estimator/estimate.hpp"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "ndcomp/core/options.hpp"
#include "ndcomp/core/text.hpp"
#include "ndcomp/core/units.hpp"

namespace ndcomp::est {
namespace {

/// Samples whose nearest points are found at once, in parallel: the window of the path held at
/// a time.
constexpr std::size_t kWindow = std::size_t{1} << 16;

/// Samples 0..n-1 a window at a time: find(tracker, k, k - first) for each sample of the
/// window, in parallel (a Tracker of the ideal path per range: its nearest points, the costly
/// part), then in_order(first, last) (what goes from sample to sample).
template <class Tracker, class Find, class InOrder>
void by_windows(const IdealPath& ideal, std::size_t n, Find find, InOrder in_order) {
  for (std::size_t first = 0; first < n; first += kWindow) {
    const std::size_t last = std::min(n, first + kWindow);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(first, last, 1024),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        Tracker tracker(ideal);
                        for (std::size_t k = r.begin(); k < r.end(); ++k) find(tracker, k, k - first);
                      });
    in_order(first, last);
  }
}

/// The branch of the path the tool is on, followed from sample to sample: the tool's foot walked
/// along the path from the sample before's, and the command point's alike, which moves on along
/// the program. At a crossing, or where the path comes back along itself, the tool, a tracking
/// error off the path, may lie nearer the other pass; the walk does not leave its own. Where the
/// two feet lie farther apart along the path than the tool from its command (after a rapid left
/// out, or the path turned back along itself), the tool's is walked to from the command's.
/// Without command points, the tool itself is the command.
class BranchTracker {
 public:
  explicit BranchTracker(const IdealPath& ideal) : ideal_(ideal) {}

  /// The foot of q (sample k's actual tool tip in the ideal path's frame) on the branch of the
  /// sample's command point.
  Foot operator()(const ToolSamples& s, std::size_t k, const Vec3& q) {
    const Vec3& command = s.command.size() == s.actual.size() ? s.command[k] : q;
    if (!command_) {
      command_ = seeded(command, nullptr);
    } else {
      // A jump (a rapid left out between the samples): the command's place is found anew.
      const double step = (command - command_point_).norm();
      command_ = step > std::max(kLostMm, 4 * step_) ? seeded(command, &*command_) : followed(command, *command_);
      step_ = step;
    }
    command_point_ = command;
    // How far along the path the tool's foot can lie from its command's.
    const double reach = 2 * (q - command).norm() + kLostMm;
    tool_ = walked(q, tool_ ? *tool_ : *command_);
    if (apart(*tool_, *command_) > reach) tool_ = walked(q, *command_);
    return *tool_;
  }

  /// The nearest point to q of the pass of `own`, q's foot on the tool's branch: `nearest` (of
  /// the whole path) where it lies on that pass, within the length along the path that the two
  /// can lie apart there; else the nearest of the chords of that pass (the walk to `own` may
  /// have stopped at a vertex of a jagged stretch).
  [[nodiscard]] Foot on_pass(const Vec3& q, const Foot& nearest, const Foot& own) {
    auto within = [&](const Foot& f) { return apart(f, own) <= 2 * (f.distance + own.distance) + kLostMm; };
    if (within(nearest)) return nearest;
    Foot best = own;
    ideal_.chords_within(q, own.distance, near_);
    for (const IdealPath::Chord& c : near_) {
      const Foot f = ideal_.on_span(c.piece, c.span, q);
      if (f.distance < best.distance && within(f)) best = f;
    }
    return best;
  }

 private:
  /// A command moving by more than this [mm] in one sample, and four times its step before,
  /// jumped; a foot walked back along the path by more than this turned onto the pass before.
  static constexpr double kLostMm = 0.05;
  /// Passes this much farther than the nearest are as near.
  static constexpr double kTieMm = 1e-6;

  /// The foot of p walked to along the path from `previous`; where that walks back (a second
  /// cut along the same line, turned back along it), the later pass where one is as near.
  [[nodiscard]] Foot followed(const Vec3& p, const Foot& previous) {
    const Foot branch = walked(p, previous);
    if (!behind(branch, previous)) return branch;
    const Foot later = seeded(p, &previous);
    return behind(later, previous) ? branch : later;
  }

  /// The nearest point of the whole path to p; where passes are as near (a plunge and the
  /// retract on its line, a line cut again), the first in program order not behind `after`
  /// (no `after`: the first; none not behind it: the nearest).
  [[nodiscard]] Foot seeded(const Vec3& p, const Foot* after) {
    const Foot nearest = ideal_.foot(p);
    ideal_.chords_within(p, nearest.distance + kTieMm, near_);
    for (const IdealPath::Chord& c : near_) {
      const Foot f = ideal_.on_span(c.piece, c.span, p);
      if (!after || !behind(f, *after)) return f;
    }
    return nearest;
  }

  /// The foot of p walked to along the path from `from`, on into the next piece where that
  /// starts about as near as the foot: the walk crosses a piece's end only from the end itself,
  /// and where the path turns back at a corner (a plunge's line meeting the contour at an obtuse
  /// angle) the foot of a point past it stops short of the end.
  [[nodiscard]] Foot walked(const Vec3& p, const Foot& from) const {
    Foot f = ideal_.follow(p, from);
    if (f.piece + 1 < ideal_.pieces() && (ideal_.point(f.piece + 1, 0) - p).norm() <= f.distance + kLostMm) {
      Foot start;
      start.piece = f.piece + 1;
      if (const Foot g = ideal_.follow(p, start); g.distance < f.distance) f = g;
    }
    return f;
  }

  /// How far apart along the path two feet lie [mm] (on different runs: infinitely).
  [[nodiscard]] double apart(const Foot& a, const Foot& b) const {
    const PathPosition pa = ideal_.position(a), pb = ideal_.position(b);
    return pa.run == pb.run ? std::fabs(pa.s - pb.s) : std::numeric_limits<double>::infinity();
  }

  /// a lies before b along the path, by more than kLostMm.
  [[nodiscard]] bool behind(const Foot& a, const Foot& b) const {
    const PathPosition pa = ideal_.position(a), pb = ideal_.position(b);
    return pa.run < pb.run || (pa.run == pb.run && pa.s < pb.s - kLostMm);
  }

  const IdealPath& ideal_;
  std::optional<Foot> command_, tool_;
  Vec3 command_point_ = Vec3::Zero();
  double step_ = 0;  ///< the command's last step [mm]
  std::vector<IdealPath::Chord> near_;
};

}  // namespace

std::vector<Deviation> deviations(const IdealPath& ideal, const ToolSamples& s, const RigidTransform& m) {
  const Eigen::Matrix3d rot = m.rotation();
  const std::size_t n = s.actual.size();
  std::vector<Deviation> out(n);
  BranchTracker branch_of(ideal);
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 q = rot.transpose() * (s.actual[k] - m.t);
    const Foot branch = branch_of(s, k, q);
    out[k] = {rot * branch.point + m.t - s.actual[k], branch};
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
/// its feet. The tool axis is compared with the ideal one at the nearest point where that lies
/// on the pass the tool is on (`branch_of`, which goes from sample to sample), else at the
/// nearest point of that pass: at a crossing the nearest point may be the other pass's.
SampleError errors_under(const IdealPath& ideal, const ToolSamples& s, std::size_t k, const RigidTransform& m,
                         double xi, const Feet& feet, BranchTracker& branch_of) {
  SampleError r;
  r.m = m;
  r.xi = xi;
  const Eigen::Matrix3d rot = m.rotation();
  const Vec3& pa = s.actual[k];
  const Vec3 q = rot.transpose() * (pa - m.t);  // P_a in the ideal path's frame
  const Foot& f = feet.placed;
  r.e = rot * f.point + m.t - pa;
  r.nd = r.e.norm();
  if (!s.actual_axis.empty()) {
    // The paper's nearest point, unless it lies on another pass of the path.
    const Foot branch = branch_of.on_pass(q, f, branch_of(s, k, q));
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

/// Each sample's errors under its placement (placement(k), zone xi(k)), in order, handed to
/// take(k, error). The feet, the costly part, in parallel a window at a time (each sample's on
/// its own); the branch, which goes from sample to sample, and the classical estimators (from
/// the command points one tracking error around) after them.
template <class Placement, class Xi, class Take>
void each_error(const IdealPath& ideal, const ToolSamples& s, Placement placement, Xi xi, Take take) {
  const std::size_t n = s.actual.size();
  std::vector<double> along;  // cumulative chord length of the command points
  if (s.command.size() == n && n > 0) {
    along.assign(n, 0.0);
    for (std::size_t k = 1; k < n; ++k) along[k] = along[k - 1] + (s.command[k] - s.command[k - 1]).norm();
  }
  std::vector<Feet> feet(std::min(n, kWindow));
  BranchTracker branch_of(ideal);
  by_windows<FeetTracker>(
      ideal, n,
      [&](FeetTracker& feet_of, std::size_t k, std::size_t w) { feet[w] = feet_of(s.actual[k], placement(k)); },
      [&](std::size_t first, std::size_t last) {
        for (std::size_t k = first; k < last; ++k) {
          SampleError r = errors_under(ideal, s, k, placement(k), xi(k), feet[k - first], branch_of);
          if (!along.empty()) classical_estimates(s, along, k, r);
          take(k, std::move(r));
        }
      });
}

/// The zone's figures of the whole path: xi, M, its re-solves and support.
void take_zone(const MinimumZone& zone, Estimate& out) {
  out.xi = zone.xi();
  out.m = zone.transform();
  out.resolves = zone.resolves();
  out.uncertified = zone.uncertified();
  out.support = zone.support();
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
  each_error(
      ideal, s, [&](std::size_t k) -> const RigidTransform& { return placements[placement[k]]; },
      [&](std::size_t k) { return xi[k]; }, [&](std::size_t k, SampleError r) { out.samples[k] = std::move(r); });
  take_zone(zone, out);
  return out;
}

FinalFigures final_figures(const IdealPath& ideal, const ToolSamples& s, const ZoneOptions& zone_options) {
  require_valid(zone_options, "ZoneOptions");
  MinimumZone zone(ideal, zone_options);
  zone.add_all(s.actual);
  FinalFigures out;
  take_zone(zone, out.estimate);
  const Estimate& e = out.estimate;
  ErrorTally tally;
  each_error(
      ideal, s, [&](std::size_t) -> const RigidTransform& { return e.m; }, [&](std::size_t) { return e.xi; },
      [&](std::size_t, const SampleError& r) { tally.add(r); });
  out.stats = tally.stats();
  return out;
}

void ErrorTally::add(const SampleError& r) {
  auto add = [](ErrorStats::Extremes& e, double v) {
    e.max = std::max(e.max, v);
    e.rms += v * v;  // the sum of squares until stats()
  };
  add(sums_.nd, r.nd);
  add(sums_.classic, r.classic);
  add(sums_.orientation_rad, r.orientation_rad);
  add(sums_.tangent, r.tangent_estimate);
  add(sums_.arc, r.arc_estimate);
  ++count_;
}

ErrorStats ErrorTally::stats() const {
  ErrorStats st = sums_;
  const double n = std::max<double>(1.0, static_cast<double>(count_));
  for (ErrorStats::Extremes* e : {&st.nd, &st.classic, &st.orientation_rad, &st.tangent, &st.arc}) {
    e->rms = std::sqrt(e->rms / n);
  }
  return st;
}

ErrorStats error_stats(const std::vector<SampleError>& samples) {
  ErrorTally tally;
  for (const SampleError& r : samples) tally.add(r);
  return tally.stats();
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
