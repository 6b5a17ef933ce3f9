#include "ndcomp/estimator/ideal_path.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "ndcomp/core/options.hpp"

namespace ndcomp::est {

IdealPath::IdealPath(const std::vector<Vec3>& points, const std::vector<Vec3>& axes, const IdealPathOptions& options,
                     const std::vector<std::size_t>& breaks) {
  require_valid(options, "IdealPathOptions");
  // Points in order without repeats, cut into pieces at corners and breaks.
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (kept.empty() || (points[i] - points[kept.back()]).norm() > options.same_point_mm ||
        std::binary_search(breaks.begin(), breaks.end(), i)) {
      kept.push_back(i);
    }
  }
  auto axis_of = [&](std::size_t i) -> Vec3 { return axes.empty() ? Vec3::UnitZ() : axes[i]; };
  std::vector<std::size_t> current;
  std::vector<char> starts_run;  // of each piece: it starts at a break
  bool current_starts_run = true;
  auto close_piece = [&] {
    if (current.empty()) return;
    starts_run.push_back(current_starts_run);
    current_starts_run = false;
    Piece c;
    double s = 0;
    for (std::size_t k = 0; k < current.size(); ++k) {
      if (k > 0) s += (points[current[k]] - points[current[k - 1]]).norm();
      c.u.push_back(s);
      c.q.push_back(points[current[k]]);
      c.a.push_back(axis_of(current[k]));
    }
    if (c.q.size() == 1) {  // a lone point: a piece of zero length
      c.u.push_back(0);
      c.q.push_back(c.q[0]);
      c.a.push_back(c.a[0]);
    }
    pieces_.push_back(std::move(c));
  };
  auto next_break = breaks.begin();
  // Each kept point's place: its piece (a corner: the piece it starts) and index there.
  std::vector<std::pair<std::uint32_t, std::size_t>> knot_of(kept.size());
  for (std::size_t k = 0; k < kept.size(); ++k) {
    bool broken = false;
    while (next_break != breaks.end() && *next_break <= kept[k]) broken = *next_break++ == kept[k];
    if (broken && k > 0) {
      close_piece();
      current.clear();
      current_starts_run = true;
    }
    current.push_back(kept[k]);
    knot_of[k] = {static_cast<std::uint32_t>(pieces_.size()), current.size() - 1};
    // (No corner where the path is broken on either side: nothing runs across a break.)
    if (k > 0 && k + 1 < kept.size() && !broken && !std::binary_search(breaks.begin(), breaks.end(), kept[k + 1])) {
      const Vec3 in = points[kept[k]] - points[kept[k - 1]], out = points[kept[k + 1]] - points[kept[k]];
      if (angle_between(in, out) > options.corner_angle_rad) {
        close_piece();
        current = {kept[k]};
        knot_of[k] = {static_cast<std::uint32_t>(pieces_.size()), 0};
      }
    }
  }
  close_piece();
  for (std::uint32_t pc = 0; pc < pieces_.size(); ++pc) {
    if (pc == 0 || starts_run[pc]) run_length_.push_back(0);
    piece_run_.push_back(static_cast<std::uint32_t>(run_length_.size() - 1));
    piece_offset_.push_back(run_length_.back());
    run_length_.back() += length(pc);
  }
  vertex_.resize(points.size());
  for (std::size_t k = 0, i = 0; k < kept.size(); ++k) {
    const auto [piece, knot] = knot_of[k];
    const std::size_t next = k + 1 < kept.size() ? kept[k + 1] : points.size();
    for (; i < next; ++i) vertex_[i] = {piece, pieces_[piece].u[knot]};  // repeats: the kept one
  }
  // The chords, and a sphere about the points' box that holds the whole path.
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (points.empty()) lo = hi = Vec3::Zero();
  center_ = (lo + hi) / 2;
  std::vector<Eigen::AlignedBox3d> boxes;
  for (std::uint32_t pc = 0; pc < pieces_.size(); ++pc) {
    const Piece& c = pieces_[pc];
    for (std::uint32_t i = 0; i + 1 < c.q.size(); ++i) {
      chords_.push_back({pc, i});
      boxes.emplace_back(c.q[i].cwiseMin(c.q[i + 1]), c.q[i].cwiseMax(c.q[i + 1]));
    }
    for (const Vec3& q : c.q) radius_ = std::max(radius_, (q - center_).norm());
  }
  std::vector<int> ids(chords_.size());
  for (std::size_t s = 0; s < chords_.size(); ++s) ids[s] = static_cast<int>(s);
  tree_.init(ids.begin(), ids.end(), boxes.begin(), boxes.end());
}

double IdealPath::length(std::uint32_t piece) const { return pieces_[piece].u.back(); }

Foot IdealPath::vertex(std::size_t index) const {
  const auto [piece, u] = vertex_[index];
  Foot f;
  f.piece = piece;
  f.u = u;
  f.point = point(piece, u);
  return f;
}

std::size_t IdealPath::span_of(const Piece& c, double u) const {
  const auto it = std::upper_bound(c.u.begin(), c.u.end(), u);
  const std::size_t i = it == c.u.begin() ? 0 : static_cast<std::size_t>(it - c.u.begin()) - 1;
  return std::min(i, c.u.size() - 2);
}

Vec3 IdealPath::point(std::uint32_t piece, double u) const {
  const Piece& c = pieces_[piece];
  const std::size_t i = span_of(c, u);
  const double h = c.u[i + 1] - c.u[i];
  const double w = h > 0 ? std::clamp((u - c.u[i]) / h, 0.0, 1.0) : 0.0;
  return c.q[i] + w * (c.q[i + 1] - c.q[i]);
}

Vec3 IdealPath::tangent(std::uint32_t piece, double u) const {
  const Piece& c = pieces_[piece];
  const std::size_t i = span_of(c, u);
  const Vec3 d = c.q[i + 1] - c.q[i];
  const double n = d.norm();
  return n > 0 ? Vec3(d / n) : Vec3::Zero();
}

Vec3 IdealPath::axis(std::uint32_t piece, double u) const {
  const Piece& c = pieces_[piece];
  const std::size_t i = span_of(c, u);
  const double h = c.u[i + 1] - c.u[i];
  const double w = h > 0 ? std::clamp((u - c.u[i]) / h, 0.0, 1.0) : 0.0;
  const Vec3 a = c.a[i] + w * (c.a[i + 1] - c.a[i]);
  const double n = a.norm();
  return n > 0 ? Vec3(a / n) : Vec3::UnitZ();
}

Foot IdealPath::on_span(std::uint32_t piece, std::size_t span, const Vec3& p) const {
  const Piece& c = pieces_[piece];
  const Vec3 d = c.q[span + 1] - c.q[span];
  const double dd = d.squaredNorm();
  const double w = dd > 0 ? std::clamp((p - c.q[span]).dot(d) / dd, 0.0, 1.0) : 0.0;
  Foot f;
  f.piece = piece;
  f.u = c.u[span] + w * (c.u[span + 1] - c.u[span]);
  f.point = c.q[span] + w * d;
  f.distance = (f.point - p).norm();
  return f;
}

Foot IdealPath::walk(std::uint32_t piece, double u, const Vec3& p) const {
  const Piece& c = pieces_[piece];
  const std::size_t last = c.u.size() - 2;
  std::size_t i = span_of(c, u);
  Foot best = on_span(piece, i, p);
  // Onwards while the foot sits on a span's end and the next span comes nearer (strictly: at a
  // convex vertex both give the vertex, and the walk stops there).
  while (i < last && best.u >= c.u[i + 1]) {
    const Foot next = on_span(piece, i + 1, p);
    if (!(next.distance < best.distance)) break;
    best = next;
    ++i;
  }
  while (i > 0 && best.u <= c.u[i]) {
    const Foot next = on_span(piece, i - 1, p);
    if (!(next.distance < best.distance)) break;
    best = next;
    --i;
  }
  return best;
}

namespace {

/// Branch and bound over the chords (Eigen's BVMinimize), keeping the nearest.
template <typename Path, typename Chord>
struct NearestChord {
  using Scalar = double;
  const Path& path;
  const std::vector<Chord>& chords;
  Vec3 p;
  double bound;  ///< nothing farther than this is wanted (a foot is known at this distance)
  Foot best;

  double minimumOnVolume(const Eigen::AlignedBox3d& box) const {
    const double d = box.exteriorDistance(p);
    return d > std::min(bound, best.distance) ? std::numeric_limits<double>::infinity() : d;
  }
  double minimumOnObject(int s) {
    const Chord& c = chords[static_cast<std::size_t>(s)];
    const Foot f = path.on_span(c.piece, c.span, p);
    if (f.distance < best.distance) best = f;
    return f.distance;
  }
};

}  // namespace

Foot IdealPath::foot(const Vec3& p) const { return nearest(p, std::numeric_limits<double>::infinity()); }

Foot IdealPath::nearest(const Vec3& p, double bound) const {
  Foot none;
  none.distance = std::numeric_limits<double>::infinity();
  if (chords_.empty()) return none;
  NearestChord<IdealPath, Chord> query{*this, chords_, p, bound, none};
  Eigen::BVMinimize(tree_, query);
  return query.best;
}

void IdealPath::chords_within(const Vec3& p, double reach, std::vector<Chord>& out) const {
  struct Within {
    const IdealPath& path;
    const Vec3& p;
    double reach;
    std::vector<std::size_t> found;
    bool intersectVolume(const Eigen::AlignedBox3d& box) const { return box.exteriorDistance(p) <= reach; }
    bool intersectObject(int s) {
      const Chord& c = path.chords_[static_cast<std::size_t>(s)];
      if (path.on_span(c.piece, c.span, p).distance <= reach) found.push_back(static_cast<std::size_t>(s));
      return false;  // all of them
    }
  } within{*this, p, reach, {}};
  Eigen::BVIntersect(tree_, within);
  std::sort(within.found.begin(), within.found.end());
  out.clear();
  for (const std::size_t s : within.found) out.push_back(chords_[s]);
}

Foot FootTracker::nearest_gathered(const Vec3& p) const {
  Foot best;
  best.distance = std::numeric_limits<double>::infinity();
  for (const IdealPath::Chord& c : near_) {
    const Foot f = path_.on_span(c.piece, c.span, p);
    if (f.distance < best.distance) best = f;
  }
  return best;
}

Foot FootTracker::operator()(const Vec3& p) {
  if (reach_ >= 0) {
    const Foot f = nearest_gathered(p);
    if (f.distance <= reach_ - (p - anchor_).norm()) return f;
  }
  const Foot f = path_.foot(p);
  if (!std::isfinite(f.distance)) return f;  // a path without chords
  anchor_ = p;
  reach_ = f.distance + margin_;
  path_.chords_within(p, reach_, near_);
  return nearest_gathered(p);  // the same choice among equally near chords as later points get
}

Foot IdealPath::follow(const Vec3& p, const Foot& previous) const {
  Foot f = walk(previous.piece, previous.u, p);
  // From a corner the foot may go on along the next piece though the walk on its own piece
  // turns back (a point past a right-angled corner, off the path towards the piece before,
  // lies nearer that piece's line short of its end than the piece's end).
  if (previous.u >= length(previous.piece) && previous.piece + 1 < pieces_.size()) {
    if (const Foot g = walk(previous.piece + 1, 0, p); g.distance < f.distance) f = g;
  } else if (previous.u <= 0 && previous.piece > 0) {
    if (const Foot g = walk(previous.piece - 1, length(previous.piece - 1), p); g.distance < f.distance) f = g;
  }
  // At a piece's end the nearest point may lie on the piece that joins there (a corner: the
  // foot is then the vertex itself, or on the next piece), and on past it: where the path
  // turns in short blocks, each a piece of its own, one sample's step passes several.
  for (;;) {
    Foot g;
    if (f.u <= 0 && f.piece > 0) {
      g = walk(f.piece - 1, length(f.piece - 1), p);
    } else if (f.u >= length(f.piece) && f.piece + 1 < pieces_.size()) {
      g = walk(f.piece + 1, 0, p);
    } else {
      return f;
    }
    if (!(g.distance < f.distance)) return f;
    f = g;
  }
}

Foot IdealPath::foot_near(const Vec3& p, const Foot& previous) const {
  // Following finds the nearest point of one branch; another branch (a crossing, a lobe coming
  // back) may be nearer. The search seeded with this distance looks only at chords nearer.
  const Foot f = follow(p, previous);
  const Foot g = nearest(p, f.distance);
  return g.distance < f.distance ? g : f;
}

std::optional<std::string> IdealPathOptions::invalid() const {
  if (!(corner_angle_rad > 0 && corner_angle_rad <= std::numbers::pi)) {
    return out_of_range("corner_angle_rad", corner_angle_rad, "in (0, pi]");
  }
  if (!(same_point_mm >= 0)) return out_of_range("same_point_mm", same_point_mm, ">= 0");
  return std::nullopt;
}

}  // namespace ndcomp::est
