#include "ndcomp/estimator/zone.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "ndcomp/core/options.hpp"
#include "ndcomp/estimator/minimax.hpp"
#include "ndcomp/estimator/norm_minimax.hpp"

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
    : path_(path), options_(options), scale_(std::max(1.0, path.radius())), pushed_(path) {
  require_valid(options, "ZoneOptions");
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

Vec3 MinimumZone::in_path_frame(const Vec3& p, const Pose& o) const {
  const Vec3 c0 = path_.center();
  return o.r.transpose() * (p - c0 - o.t) + c0;
}

Vec3 MinimumZone::matched(Sample& s, const Pose& o) const {
  if (options_.matching == Matching::kPaper) return s.foot.point;  // its pair, held
  s.foot = path_.foot_near(in_path_frame(s.p, o), s.foot);
  return s.foot.point;
}

Vec3 MinimumZone::placed(const Pose& o, const Vec3& c) const {
  const Vec3& c0 = path_.center();
  return o.r * (c - c0) + c0 + o.t;
}

double MinimumZone::evaluate(Sample& s, const Pose& o) const { return (placed(o, matched(s, o)) - s.p).norm(); }

std::optional<double> MinimumZone::beyond(Sample& s, const Pose& o, double edge) const {
  if (options_.matching == Matching::kPaper) {
    const double d = evaluate(s, o);
    return d > edge ? std::optional(d) : std::nullopt;
  }
  // The nearest point of its own branch bounds the distance: within the edge, no other branch
  // needs looking at (the whole path's search, the costly part, only for the few beyond).
  const Vec3 q = in_path_frame(s.p, o);
  if (const Foot f = path_.follow(q, s.foot); f.distance <= edge) {
    s.foot = f;
    return std::nullopt;
  }
  s.foot = path_.foot_near(q, s.foot);
  return s.foot.distance > edge ? std::optional(s.foot.distance) : std::nullopt;
}

MinimumZone::Linear MinimumZone::linearise(Sample& s, const Pose& o) const {
  matched(s, o);
  return linearise(s, s.foot, o);
}

MinimumZone::Linear MinimumZone::linearise(const Sample& s, const Foot& foot, const Pose& o) const {
  const Vec3 ideal = foot.point, c = ideal - path_.center();
  Linear l;
  l.r = placed(o, ideal) - s.p;
  // The matched point's motion with M (the foot held: it is optimal, so its own motion is of
  // second order), without the part along the curve, which only slides the foot (except at a
  // piece's end, where the foot stays).
  l.j.col(0) = o.rg * o.rb * drot(0, o.a) * c / scale_;
  l.j.col(1) = o.rg * drot(1, o.b) * o.ra * c / scale_;
  l.j.col(2) = drot(2, o.g) * o.rb * o.ra * c / scale_;
  l.j.rightCols<3>().setIdentity();
  if (options_.matching == Matching::kZone && foot.u > 0 && foot.u < path_.length(foot.piece)) {
    const Vec3 tangent = o.r * path_.tangent(foot.piece, foot.u);
    if (tangent.squaredNorm() > 0) {
      const Vec3 u = tangent.normalized();
      l.j -= u * (u.transpose() * l.j);
    }
  }
  return l;
}

double MinimumZone::distance(std::size_t j, const RigidTransform& m) const {
  const Sample& s = samples_[j];
  if (options_.matching == Matching::kPaper) return (m.apply(s.foot.point) - s.p).norm();
  const Vec3 q = m.rotation().transpose() * (s.p - m.t);
  return path_.foot(q).distance;
}

double MinimumZone::push(const Vec3& actual) {
  Sample s;
  s.p = actual;
  const Pose o = pose(x_.data());
  if (options_.matching == Matching::kPaper) {
    s.foot = path_.foot(actual);  // its pair, taken once
  } else {
    s.foot = pushed_(in_path_frame(actual, o));  // the samples come in order: tracked
  }
  const double d = (placed(o, s.foot.point) - s.p).norm();
  samples_.push_back(s);
  if (samples_.size() % kBlock == 0) add_block(pose(reference_x_.data()));
  return d;
}

void MinimumZone::add(const Vec3& actual) {
  const double d = push(actual);
  if (d <= xi_ + options_.tolerance_mm) return;
  if (d <= lower_ + options_.accuracy_mm) {
    xi_ = d;
    if (taken_.size() == kTakenKept) taken_.erase(taken_.begin());
    taken_.push_back(samples_.size() - 1);
    return;
  }
  support_.insert(support_.end(), taken_.begin(), taken_.end());
  taken_.clear();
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
}

MinimumZone::Block MinimumZone::make_block(std::size_t first, const Pose& reference) {
  // Any point of the curve bounds a sample's distance: its present matched point does.
  Block b;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo, rlo = lo, rhi = hi;
  std::array<Vec3, kBlock> residual;
  for (std::size_t j = first; j < first + kBlock; ++j) {
    Sample& s = samples_[j];
    const Vec3 c = s.foot.point;
    const Vec3 r = residual[j - first] = placed(reference, c) - s.p;
    s.reference = r.norm();
    b.reference = std::max(b.reference, s.reference);
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
    rlo = rlo.cwiseMin(r);
    rhi = rhi.cwiseMax(r);
  }
  b.center = (lo + hi) / 2;
  b.radius = (hi - lo).norm() / 2;
  b.residual = (rlo + rhi) / 2;
  for (const Vec3& r : residual) b.spread = std::max(b.spread, (r - b.residual).norm());
  for (std::size_t k = 0; k < kBlock; ++k) b.order[k] = static_cast<std::uint8_t>(k);
  std::sort(b.order.begin(), b.order.end(), [&](std::uint8_t u, std::uint8_t v) {
    return samples_[first + u].reference > samples_[first + v].reference;
  });
  return b;
}

std::vector<std::pair<double, std::size_t>> MinimumZone::verify(const Placement& x, double z) {
  // d_j(x) <= |M_x c_j - p_j| = |r_j + (M_x - M_ref) c_j| for the point c_j a sample's reference
  // residual r_j was taken to, c_j in its block's sphere and r_j in its residual sphere: so a
  // whole block is settled by one product unless it lies near the zone's edge. A sample of such
  // a block is bounded by its distance to its last matched point moved by M, and only then
  // computed.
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
    if ((placed(o, s.foot.point) - s.p).norm() <= edge) return;
    if (const auto d = beyond(s, o, edge)) found[unit].emplace_back(*d, j);
  };
  // The farthest M moves a point of the sphere, and the farthest a block's sample lies from it.
  auto motion_of = [&](const Block& k) { return (dr * (k.center - c0) + dt).norm() + dr_norm * k.radius; };
  auto settled = [&](const Block& k, double motion) {
    const double moved = (k.residual + dr * (k.center - c0) + dt).norm() + k.spread + dr_norm * k.radius;
    return std::min(k.reference + motion, moved) <= edge;
  };
  auto check_block = [&](std::size_t unit, std::size_t b) {
    const Block& k = blocks_[b];
    const double motion = motion_of(k);
    if (settled(k, motion)) return;
    for (const std::uint8_t i : k.order) {  // largest reference first: stop at the first inside
      const std::size_t j = b * kBlock + i;
      if (samples_[j].reference + motion <= edge) break;
      check(unit, j, motion);
    }
  };
  auto verify_unit = [&](std::size_t g) {
    if (g < grouped) {
      if (settled(groups_[g], motion_of(groups_[g]))) return;
      for (std::size_t b = g * kBlock; b < (g + 1) * kBlock; ++b) check_block(g, b);
    } else if (g == grouped) {
      for (std::size_t b = grouped * kBlock; b < blocks_.size(); ++b) check_block(g, b);
    } else {
      for (std::size_t j = blocks_.size() * kBlock; j < samples_.size(); ++j)
        check(g, j, std::numeric_limits<double>::infinity());
    }
  };
  // In parallel only where the groups are many: waking the threads costs more than a few.
  if (grouped >= kParallelGroups) {
    tbb::parallel_for(std::size_t{0}, units, verify_unit);
  } else {
    for (std::size_t g = 0; g < units; ++g) verify_unit(g);
  }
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
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo, rlo = lo, rhi = hi;
  for (std::size_t b = first; b < first + kBlock; ++b) {
    g.reference = std::max(g.reference, blocks_[b].reference);
    lo = lo.cwiseMin(blocks_[b].center);
    hi = hi.cwiseMax(blocks_[b].center);
    rlo = rlo.cwiseMin(blocks_[b].residual);
    rhi = rhi.cwiseMax(blocks_[b].residual);
  }
  g.center = (lo + hi) / 2;
  g.residual = (rlo + rhi) / 2;
  for (std::size_t b = first; b < first + kBlock; ++b) {
    g.radius = std::max(g.radius, (blocks_[b].center - g.center).norm() + blocks_[b].radius);
    g.spread = std::max(g.spread, (blocks_[b].residual - g.residual).norm() + blocks_[b].spread);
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

/// The registration of a set of samples as the trust region sees it: at a placement, every
/// distance linearised with its foot sliding along the path, and the model solved with each
/// choice at the corners; the samples' feet followed from trial to trial.
class MinimumZone::Registration final : public MinimaxProblem<Placement> {
 public:
  Registration(MinimumZone& zone, const std::vector<std::size_t>& set, const NormMinimax* hint)
      : zone_(zone), set_(set), feet_(set.size()), trial_(set.size()), lin_(set.size()), terms_(set.size()) {
    for (std::size_t k = 0; k < set.size(); ++k) feet_[k] = zone.samples_[set[k]].foot;
    // The last solution of each choice at the corners starts the next step's model of it.
    if (hint != nullptr) last_.fill(*hint);
  }

  Model model(const Placement& x, const NormMinimaxOptions& options) override {
    // The linear model at x: each distance |r_j + B_j dx|.
    const Pose o = zone_.pose(x.data());
    Model out;
    for (std::size_t k = 0; k < set_.size(); ++k) {
      Sample s = zone_.samples_[set_[k]];
      s.foot = feet_[k];
      lin_[k] = zone_.linearise(s, o);
      feet_[k] = s.foot;
      out.value = std::max(out.value, lin_[k].r.norm());
      terms_[k].a = lin_[k].r;
      terms_[k].b = lin_[k].j;
    }
    // A sample inside a corner is at the smaller distance of the two pieces: not one convex
    // term. Where the other piece is within reach (the zone's width and four times the step of
    // the model without it), the model is solved with each choice for the (at most kCornerSamples)
    // nearest such samples; the step is the best model's, the bound the least of their bounds.
    out.step = minimize_max_norm(terms_, options, &last_[0]);
    last_[0] = out.step;
    out.lower_bound = out.step.lower_bound;
    const std::vector<Alternative> corner = zone_.alternatives(set_, feet_, lin_, o, out.value + 4 * out.step.y.norm());
    for (std::size_t choice = 1; choice < (std::size_t{1} << corner.size()); ++choice) {
      for (std::size_t i = 0; i < corner.size(); ++i) {
        const Linear& l = (choice >> i) & 1 ? corner[i].lin : lin_[corner[i].k];
        terms_[corner[i].k].a = l.r;
        terms_[corner[i].k].b = l.j;
      }
      NormMinimax solved = minimize_max_norm(terms_, options, &last_[choice]);
      last_[choice] = solved;
      out.lower_bound = std::min(out.lower_bound, solved.lower_bound);
      if (solved.value < out.step.value) out.step = solved;
    }
    return out;
  }

  double trial(const Placement& x) override {
    trial_ = feet_;
    return zone_.worst(set_, zone_.pose(x.data()), trial_);
  }
  void accept_trial() override { feet_.swap(trial_); }

  /// The samples keep the feet of the placement held.
  void keep_feet() const {
    for (std::size_t k = 0; k < set_.size(); ++k) zone_.samples_[set_[k]].foot = feet_[k];
  }

 private:
  MinimumZone& zone_;
  const std::vector<std::size_t>& set_;
  std::vector<Foot> feet_, trial_;
  std::vector<Linear> lin_;
  std::vector<NormTerm> terms_;
  std::array<NormMinimax, std::size_t{1} << kCornerSamples> last_;
};

MinimaxSummary<MinimumZone::Placement> MinimumZone::fit(const std::vector<std::size_t>& set, const Placement& x,
                                                        const NormMinimax* hint) {
  Registration registration(*this, set, hint);
  MinimaxOptions solver;
  solver.certificate = options_.certificate_mm;
  solver.max_steps = kMaxSteps;
  solver.max_radius = kMaxRadius;
  MinimaxSummary<Placement> out = minimize_max<Placement>(registration, x, solver);
  registration.keep_feet();
  return out;
}

std::vector<MinimumZone::Alternative> MinimumZone::alternatives(const std::vector<std::size_t>& set,
                                                                const std::vector<Foot>& feet,
                                                                const std::vector<Linear>& lin, const Pose& o,
                                                                double reach) const {
  std::vector<std::pair<double, Alternative>> found;
  if (options_.matching == Matching::kPaper) return {};
  const Vec3 c0 = path_.center();
  for (std::size_t k = 0; k < set.size(); ++k) {
    const Foot& f = feet[k];
    const Sample& s = samples_[set[k]];
    const Vec3 q = o.r.transpose() * (s.p - c0 - o.t) + c0;
    const double d = lin[k].r.norm();
    // The neighbouring piece across a corner at either end of the foot's piece, if the foot is
    // within reach of that end.
    for (const bool at_start : {true, false}) {
      const double to_end = at_start ? f.u : path_.length(f.piece) - f.u;
      const std::int64_t other = static_cast<std::int64_t>(f.piece) + (at_start ? -1 : 1);
      if (to_end > reach || other < 0 || other >= static_cast<std::int64_t>(path_.pieces())) continue;
      const auto neighbour = static_cast<std::uint32_t>(other);
      if (path_.position({neighbour, 0, {}, 0}).run != path_.position(f).run) continue;  // a break
      const Foot g = path_.on_span(neighbour, at_start ? path_.spans(neighbour) - 1 : 0, q);
      if (g.distance > d + reach) continue;
      found.push_back({g.distance - d, {k, linearise(s, g, o)}});
    }
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Alternative> out;
  for (std::size_t i = 0; i < std::min(found.size(), kCornerSamples); ++i) out.push_back(found[i].second);
  return out;
}

double MinimumZone::worst(const std::vector<std::size_t>& set, const Pose& o, std::vector<Foot>& feet) const {
  double z = 0;
  for (std::size_t k = 0; k < set.size(); ++k) {
    Sample s = samples_[set[k]];
    s.foot = feet[k];
    z = std::max(z, evaluate(s, o));
    feet[k] = s.foot;
  }
  return z;
}

void MinimumZone::solve(int rounds) {
  std::vector<std::size_t> set = support_;
  MinimaxSummary<Placement> previous;
  for (int round = 0; round < rounds; ++round) {
    ++resolves_;
    // The last support's multipliers start the model's active terms (the new sample's too).
    NormMinimax hint;
    for (std::size_t k = 0; k < set.size(); ++k) {
      hint.active.push_back(k);
      // (the new sample: beyond the maximum now, so active with a share)
      hint.multipliers.push_back(k < support_weights_.size() ? support_weights_[k]
                                                             : 1.0 / static_cast<double>(set.size()));
    }
    // From the last M; where that cannot be certified (a poor start far from the optimum),
    // from the identity too, and the better of the two.
    MinimaxSummary<Placement> best = fit(set, x_, round == 0 ? &hint : &previous.model);
    if (!best.certified()) {
      const MinimaxSummary<Placement> fresh = fit(set, Placement::Zero(), nullptr);
      if ((fresh.certified() && fresh.value <= best.value + options_.certificate_mm) || fresh.value < best.value) {
        best = fresh;
      }
      if (!best.certified()) ++uncertified_;
    }
    std::vector<std::pair<double, std::size_t>> outside = verify(best.x, best.value);
    x_ = best.x;
    previous = best;
    if (outside.empty()) {
      xi_ = best.value;
      if (best.certified()) lower_ = std::max(lower_, best.value);
      // The new support: the samples on the zone's boundary (the largest distances; evaluated
      // once more, from the feet the verification left).
      std::vector<std::pair<double, std::size_t>> active;
      const Pose o = pose(x_.data());
      for (std::size_t k = 0; k < set.size(); ++k) active.emplace_back(evaluate(samples_[set[k]], o), k);
      std::sort(active.rbegin(), active.rend());
      support_.clear();
      support_weights_.clear();
      std::vector<double> weight(set.size(), 0.0);
      for (std::size_t i = 0; i < best.model.active.size(); ++i)
        weight[best.model.active[i]] = best.model.multipliers[i];
      for (const auto& [d, k] : active) {
        if (support_.size() < options_.max_support && d >= best.value - 1e-6 * std::max(1.0, best.value)) {
          support_.push_back(set[k]);
          support_weights_.push_back(weight[k]);
        }
      }
      // Many samples looked at one by one: the reference is stale.
      if (checked_ > samples_.size() / 8 + kBlock) refresh_reference();
      return;
    }
    std::sort(outside.rbegin(), outside.rend());
    for (std::size_t k = 0; k < std::min<std::size_t>(4, outside.size()); ++k) set.push_back(outside[k].second);
  }
  // Not settled in `rounds` (not seen): keep the last M with its true zone.
  ++uncertified_;
  xi_ = 0;
  const Pose o = pose(x_.data());
  for (Sample& s : samples_) xi_ = std::max(xi_, evaluate(s, o));
}

std::optional<std::string> ZoneOptions::invalid() const {
  if (!(tolerance_mm >= 0)) return out_of_range("tolerance_mm", tolerance_mm, ">= 0");
  if (!(certificate_mm > 0)) return out_of_range("certificate_mm", certificate_mm, "> 0");
  if (!(accuracy_mm >= 0)) return out_of_range("accuracy_mm", accuracy_mm, ">= 0");
  if (max_support < 1) return out_of_range("max_support", static_cast<double>(max_support), ">= 1");
  return std::nullopt;
}

}  // namespace ndcomp::est
