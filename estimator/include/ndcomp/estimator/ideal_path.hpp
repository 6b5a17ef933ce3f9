#pragma once
/// The ideal tool-tip path: the polyline through the ideal tool-tip points (the program's own
/// geometry, which the caller densifies where it is curved: pred::programmed_path), cut into
/// pieces at corners and breaks, with the ideal tool axis interpolated along it; exact foot
/// points on the polyline, found from a bounding-volume hierarchy (Eigen's KdBVH) over its
/// chords. Never a curve fitted through the points: a long line followed by short blocks would
/// bulge (DESIGN.md, estimator).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <unsupported/Eigen/BVH>
#include <vector>

namespace ndcomp::est {

using Vec3 = Eigen::Vector3d;

/// The angle between two directions [rad], accurate near 0 and near pi.
inline double angle_between(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

struct IdealPathOptions {
  double corner_angle_rad = 0.1;  ///< a turn sharper than this between chords splits the path
  double same_point_mm = 1e-9;    ///< points closer than this are one point
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// Where a point's foot lies on the ideal path.
struct Foot {
  std::uint32_t piece = 0;
  double u = 0;  ///< length along the piece [mm]
  Vec3 point = Vec3::Zero();
  double distance = 0;  ///< from the query point [mm]
};

/// Where a foot lies along the path: its run (the pieces joined end to end between two breaks)
/// and the length along that run [mm].
struct PathPosition {
  std::uint32_t run = 0;
  double s = 0;
};

class IdealPath {
 public:
  /// Points and tool axes (unit) in path order; axes may be empty (then axis() is +z). The path
  /// runs straight from each point to the next; a new piece starts at every corner and at every
  /// index in `breaks` (ascending), where the path does not run from the point before (a rapid
  /// move left out).
  IdealPath(const std::vector<Vec3>& points, const std::vector<Vec3>& axes, const IdealPathOptions& options = {},
            const std::vector<std::size_t>& breaks = {});

  [[nodiscard]] std::size_t pieces() const { return pieces_.size(); }
  [[nodiscard]] std::size_t chords() const { return chords_.size(); }
  [[nodiscard]] double length(std::uint32_t piece) const;
  [[nodiscard]] Vec3 point(std::uint32_t piece, double u) const;
  /// Unit direction of the chord at u (at a point between chords, of the one after it).
  [[nodiscard]] Vec3 tangent(std::uint32_t piece, double u) const;
  /// Unit; between two points the direction between theirs, in proportion to the length.
  [[nodiscard]] Vec3 axis(std::uint32_t piece, double u) const;
  /// The nearest point of the whole path to p.
  [[nodiscard]] Foot foot(const Vec3& p) const;
  /// The nearest point on the branch of a previous foot (sequential samples): the nearest
  /// point walked to along the chords from it, across piece ends.
  [[nodiscard]] Foot follow(const Vec3& p, const Foot& previous) const;
  /// The nearest point of the whole path, as foot(p), found faster from a previous foot.
  [[nodiscard]] Foot foot_near(const Vec3& p, const Foot& previous) const;
  /// The foot of input point `index` itself (a corner: the start of the piece after it; a
  /// repeated point: the one kept), so that a point the path passes twice is not mistaken.
  [[nodiscard]] Foot vertex(std::size_t index) const;
  /// Runs: pieces joined end to end (a corner joins them, a break parts them).
  [[nodiscard]] std::size_t runs() const { return run_length_.size(); }
  [[nodiscard]] double run_length(std::uint32_t run) const { return run_length_[run]; }
  [[nodiscard]] PathPosition position(const Foot& f) const {
    return {piece_run_[f.piece], piece_offset_[f.piece] + f.u};
  }
  /// Bounding sphere of all points (for displacement bounds of small rigid motions).
  [[nodiscard]] const Vec3& center() const { return center_; }
  [[nodiscard]] double radius() const { return radius_; }
  /// Spans (chords) of a piece.
  [[nodiscard]] std::size_t spans(std::uint32_t piece) const { return pieces_[piece].q.size() - 1; }
  /// The nearest point of span `span` (between points span and span + 1) of a piece to p.
  [[nodiscard]] Foot on_span(std::uint32_t piece, std::size_t span, const Vec3& p) const;
  /// A span of a piece.
  struct Chord {
    std::uint32_t piece, span;
  };
  /// The chords that come within `reach` of p, in path order.
  void chords_within(const Vec3& p, double reach, std::vector<Chord>& out) const;

 private:
  struct Piece {
    std::vector<double> u;  ///< cumulative length at each point
    std::vector<Vec3> q;    ///< the points
    std::vector<Vec3> a;    ///< their tool axes
  };
  [[nodiscard]] std::size_t span_of(const Piece& c, double u) const;
  /// The nearest point found walking along a piece's chords from u.
  [[nodiscard]] Foot walk(std::uint32_t piece, double u, const Vec3& p) const;
  /// The nearest point among the chords nearer than `bound` to p (none: distance infinite).
  [[nodiscard]] Foot nearest(const Vec3& p, double bound) const;

  std::vector<Piece> pieces_;
  std::vector<std::pair<std::uint32_t, double>> vertex_;  ///< (piece, u) of each input point
  std::vector<std::uint32_t> piece_run_;
  std::vector<double> piece_offset_, run_length_;
  std::vector<Chord> chords_;
  Eigen::KdBVH<double, 3, int> tree_;  ///< over the chords' boxes
  Vec3 center_ = Vec3::Zero();
  double radius_ = 0;
};

/// The nearest points of the whole path to a sequence of nearby points (a motion's samples,
/// in order), as IdealPath::foot gives them, faster: the chords within reach of an anchor
/// point are gathered once, and a later point's nearest among them is the path's nearest
/// while it is nearer than reach - |p - anchor| (every other chord is farther). `margin`:
/// how much farther than the anchor's foot the reach goes (valid for about half of it of
/// travel; a larger one gathers more chords).
class FootTracker {
 public:
  explicit FootTracker(const IdealPath& path, double margin_mm = 0.2) : path_(path), margin_(margin_mm) {}
  Foot operator()(const Vec3& p);

 private:
  [[nodiscard]] Foot nearest_gathered(const Vec3& p) const;

  const IdealPath& path_;
  double margin_;
  Vec3 anchor_ = Vec3::Zero();
  double reach_ = -1;  ///< none gathered yet
  std::vector<IdealPath::Chord> near_;
};

}  // namespace ndcomp::est
