#include "ndcomp/estimator/ideal_path.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace ndcomp::est {
namespace {

/// Second derivatives m of the not-a-knot cubic spline through (u, q): interior equations
/// h[i-1] m[i-1] + 2 (h[i-1] + h[i]) m[i] + h[i] m[i+1] = 6 (slope[i] - slope[i-1]), the third
/// derivative continuous across the second and the last-but-one knot (so the end spans are no
/// worse than the others, unlike natural ends), solved as a tridiagonal system.
std::vector<Vec3> not_a_knot_spline(const std::vector<double>& u, const std::vector<Vec3>& q) {
  const std::size_t n = q.size();
  std::vector<Vec3> m(n, Vec3::Zero());
  if (n < 3) return m;
  std::vector<double> h(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) h[i] = u[i + 1] - u[i];
  auto rhs = [&](std::size_t i) { return Vec3(6 * ((q[i + 1] - q[i]) / h[i] - (q[i] - q[i - 1]) / h[i - 1])); };
  if (n == 3) {  // one parabola
    m[0] = m[1] = m[2] = 2 * ((q[2] - q[1]) / h[1] - (q[1] - q[0]) / h[0]) / (h[0] + h[1]);
    return m;
  }
  // Unknowns m[1..n-2] (at least two here): sub-diagonal a, diagonal b, super-diagonal c, right-hand side d.
  const std::size_t k = n - 2;
  std::vector<double> a(k), b(k), c(k);
  std::vector<Vec3> d(k);
  for (std::size_t j = 0; j < k; ++j) {
    const std::size_t i = j + 1;
    a[j] = h[i - 1];
    b[j] = 2 * (h[i - 1] + h[i]);
    c[j] = h[i];
    d[j] = rhs(i);
  }
  // m[0] = m[1] + h0 (m[1] - m[2]) / h1, and the same at the other end.
  b[0] = 3 * h[0] + 2 * h[1] + h[0] * h[0] / h[1];
  c[0] = h[1] - h[0] * h[0] / h[1];
  const double he = h[n - 2], hp = h[n - 3];
  a[k - 1] = hp - he * he / hp;
  b[k - 1] = 2 * hp + 3 * he + he * he / hp;
  for (std::size_t j = 1; j < k; ++j) {  // forward elimination
    const double w = a[j] / b[j - 1];
    b[j] -= w * c[j - 1];
    d[j] -= w * d[j - 1];
  }
  std::vector<Vec3> x(k);
  x[k - 1] = d[k - 1] / b[k - 1];
  for (std::size_t j = k - 1; j-- > 0;) x[j] = (d[j] - c[j] * x[j + 1]) / b[j];
  for (std::size_t j = 0; j < k; ++j) m[j + 1] = x[j];
  m[0] = m[1] + h[0] * (m[1] - m[2]) / h[1];
  m[n - 1] = m[n - 2] + he * (m[n - 2] - m[n - 3]) / hp;
  return m;
}

struct SpanEval {
  Vec3 c, d1, d2;
};

SpanEval eval_span(const std::vector<double>& u, const std::vector<Vec3>& q,
                   const std::vector<Vec3>& m, std::size_t i, double x) {
  const double h = u[i + 1] - u[i];
  const double a = (u[i + 1] - x) / h, b = (x - u[i]) / h;
  SpanEval e;
  e.c = a * q[i] + b * q[i + 1] + ((a * a * a - a) * m[i] + (b * b * b - b) * m[i + 1]) * (h * h / 6);
  e.d1 = (q[i + 1] - q[i]) / h + (-(3 * a * a - 1) * m[i] + (3 * b * b - 1) * m[i + 1]) * (h / 6);
  e.d2 = a * m[i] + b * m[i + 1];
  return e;
}

}  // namespace

IdealPath::IdealPath(const std::vector<Vec3>& points, const std::vector<Vec3>& axes,
                     const IdealPathOptions& options, const std::vector<std::size_t>& breaks) {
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
    c.m = not_a_knot_spline(c.u, c.q);
    c.am = not_a_knot_spline(c.u, c.a);
    pieces_.push_back(std::move(c));
  };
  auto next_break = breaks.begin();
  // Each kept point's place: its piece (a corner: the piece it starts) and knot there.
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
  // The densification, and a sphere about the points' box that holds the whole curve.
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (points.empty()) lo = hi = Vec3::Zero();
  center_ = (lo + hi) / 2;
  for (std::uint32_t pc = 0; pc < pieces_.size(); ++pc) {
    const Piece& c = pieces_[pc];
    for (std::uint32_t i = 0; i + 1 < c.u.size(); ++i) {
      const double h = c.u[i + 1] - c.u[i];
      const double curvature = std::max(c.m[i].norm(), c.m[i + 1].norm());
      const int parts = std::max(1, static_cast<int>(std::ceil(h * std::sqrt(curvature / (8 * options.delta_max_mm)))));
      for (int k = 0; k < parts; ++k) {
        const double u0 = c.u[i] + h * k / parts, u1 = c.u[i] + h * (k + 1) / parts;
        segments_.push_back({pc, i, u0, u1, point(pc, u0), point(pc, u1)});
        radius_ = std::max({radius_, (segments_.back().p0 - center_).norm() + options.delta_max_mm,
                            (segments_.back().p1 - center_).norm() + options.delta_max_mm});
      }
    }
  }
  margin_ = 4 * options.delta_max_mm;
  std::vector<int> ids(segments_.size());
  std::vector<Eigen::AlignedBox3d> boxes;
  boxes.reserve(segments_.size());
  for (std::size_t s = 0; s < segments_.size(); ++s) {
    ids[s] = static_cast<int>(s);
    boxes.emplace_back(segments_[s].p0.cwiseMin(segments_[s].p1), segments_[s].p0.cwiseMax(segments_[s].p1));
  }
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
  return eval_span(c.u, c.q, c.m, span_of(c, u), u).c;
}

Vec3 IdealPath::tangent(std::uint32_t piece, double u) const {
  const Piece& c = pieces_[piece];
  return eval_span(c.u, c.q, c.m, span_of(c, u), u).d1;
}

Vec3 IdealPath::axis(std::uint32_t piece, double u) const {
  const Piece& c = pieces_[piece];
  const Vec3 a = eval_span(c.u, c.a, c.am, span_of(c, u), u).c;
  const double n = a.norm();
  return n > 0 ? Vec3(a / n) : Vec3::UnitZ();
}

Foot IdealPath::refine(std::uint32_t piece, double u, const Vec3& p) const {
  const Piece& c = pieces_[piece];
  const double end = c.u.back();
  // Newton on f(u) = C'(u) . (C(u) - p), kept inside the piece.
  for (int it = 0; it < 30; ++it) {
    const SpanEval e = eval_span(c.u, c.q, c.m, span_of(c, u), u);
    const Vec3 r = e.c - p;
    const double f = e.d1.dot(r), df = e.d2.dot(r) + e.d1.squaredNorm();
    if (df <= 0) break;
    const double next = std::clamp(u - f / df, 0.0, end);
    const bool done = std::fabs(next - u) < 1e-13 * std::max(1.0, end);
    u = next;
    if (done) break;
  }
  Foot f;
  f.piece = piece;
  f.u = u;
  f.point = point(piece, u);
  f.distance = (f.point - p).norm();
  return f;
}

namespace {

/// Branch and bound over the segments (Eigen's BVMinimize): every chord within `margin` of the
/// nearest is kept, since the exact foot may lie on any of them (chord error, piece ends).
template <typename Segment>
struct NearestChords {
  using Scalar = double;
  const std::vector<Segment>& segments;
  Vec3 p;
  double margin;
  double bound;  ///< nothing farther than this is wanted (a foot is known at this distance)
  struct Chord {
    double distance;
    int segment;
    double t;  ///< where along it
  };
  std::vector<Chord> found;

  double minimumOnVolume(const Eigen::AlignedBox3d& box) const {
    const double d = box.exteriorDistance(p);
    return d > bound + margin ? std::numeric_limits<double>::infinity() : d - margin;
  }
  double minimumOnObject(int s) {
    const Segment& g = segments[static_cast<std::size_t>(s)];
    const Vec3 d = g.p1 - g.p0;
    const double t = d.squaredNorm() > 0 ? std::clamp((p - g.p0).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    const double dist = (g.p0 + t * d - p).norm();
    found.push_back({dist, s, t});
    return dist;
  }
};

}  // namespace

Foot IdealPath::foot(const Vec3& p) const { return nearest(p, std::numeric_limits<double>::infinity()); }

Foot IdealPath::nearest(const Vec3& p, double bound) const {
  Foot best;
  best.distance = std::numeric_limits<double>::infinity();
  if (segments_.empty()) return best;
  NearestChords<Segment> query{segments_, p, margin_, bound, {}};
  const double closest = Eigen::BVMinimize(tree_, query);
  for (const auto& c : query.found) {
    if (c.distance > closest + margin_) continue;
    const Segment& g = segments_[static_cast<std::size_t>(c.segment)];
    const Foot f = refine(g.piece, g.u0 + c.t * (g.u1 - g.u0), p);
    if (f.distance < best.distance) best = f;
  }
  return best;
}

Foot IdealPath::follow(const Vec3& p, const Foot& previous) const {
  Foot f = refine(previous.piece, previous.u, p);
  // At a piece's end the nearest point may lie on the piece that joins there (a corner: the
  // foot is then the vertex itself, or on the next piece).
  const double end = length(previous.piece);
  if (f.u <= 0 && previous.piece > 0) {
    const Foot g = refine(previous.piece - 1, length(previous.piece - 1), p);
    if (g.distance < f.distance) f = g;
  } else if (f.u >= end && previous.piece + 1 < pieces_.size()) {
    const Foot g = refine(previous.piece + 1, 0, p);
    if (g.distance < f.distance) f = g;
  }
  return f;
}

Foot IdealPath::foot_near(const Vec3& p, const Foot& previous) const {
  // Following finds the nearest point of one branch; another branch (a crossing, a lobe coming
  // back) may be nearer. The search seeded with this distance looks only at chords nearer.
  const Foot f = follow(p, previous);
  const Foot g = nearest(p, f.distance);
  return g.distance < f.distance ? g : f;
}

}  // namespace ndcomp::est
