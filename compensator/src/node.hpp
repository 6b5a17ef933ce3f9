#pragma once
// The points the compensation moves (nodes) and where they go: one at the end of every linear
// feed move whose block can take words of its own, more inside a move where the error bends
// away from a straight line between its nodes.

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "error_profile.hpp"
#include "ndcomp/compensator/compensate.hpp"
#include "ndcomp/estimator/ideal_path.hpp"
#include "ndcomp/kinematics/machine.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/toolpath.hpp"
#include "ndcomp/predictor/path.hpp"

namespace ndcomp::comp {

using est::Vec3;

/// A point of the program that the correction moves: the end of a linear feed move, or a point
/// inserted inside one (at `fraction` of it). Where the machine stops at a move's end every axis
/// reaches its command at rest, so that point is met exactly and held (`pinned`).
struct Node {
  std::size_t move = 0;  ///< index into the original Toolpath::moves
  double fraction = 1;   ///< of the move's path parameter
  bool pinned = false;
  kin::JointVector q = kin::JointVector::Zero();  ///< programmed axes
  double tool_mm = 0;                             ///< its tool's length (pred::Segment::tool_mm)
  kin::ToolPose pose;                             ///< programmed tool pose
  est::PathPosition place;                        ///< where it lies along the ideal path
  Vec3 correction = Vec3::Zero();                 ///< added to the programmed tool tip
  Vec3 turn = Vec3::Zero();                       ///< added to the programmed tool axis (then made unit)
  bool at_limit = false;                          ///< its correction was held back at an axis limit

  /// Whether its point is not where the program puts it.
  [[nodiscard]] bool moved() const { return fraction < 1 || !correction.isZero() || !turn.isZero(); }
};

/// Whether the program names axis a anywhere: the corrected program writes no other letter (a
/// 3-axis program is corrected with X Y Z alone).
bool programmed_axis(const nc::Toolpath& tp, int a);

/// Whether the corrected program writes axis a of a node: a linear axis the program names, a
/// rotary one it names where the node turns the tool axis or splits its move.
bool written_axis(const nc::Toolpath& tp, const Node& n, int a);

/// Where nodes go on one program, and the stretches their corrections are averaged over.
class NodePlacement {
 public:
  /// `own`: the ideal path is the program's own geometry (not a design curve).
  NodePlacement(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m, const pred::Path& path,
                const pred::ProgrammedPath& programmed, const est::IdealPath& ideal, bool own);

  /// One node at the end of every linear feed move (arcs keep their programmed geometry), in
  /// program order.
  [[nodiscard]] std::vector<Node> at_block_ends() const;
  /// `nodes` with a node inserted inside a move wherever the error between two of its nodes
  /// bends away from the straight line between its values at them by more than the tolerance
  /// (nodes at the block ends alone cannot follow it: the start from rest after a stop), where
  /// it strays most; kept sorted by (move, fraction).
  [[nodiscard]] std::vector<Node> inserted_where_the_error_bends(std::vector<Node> nodes, const ErrorProfile& errors,
                                                                 const CompensateOptions& options) const;
  /// The stretch of its run between the stops around each node (a stop: its own place): what
  /// the averages may mix. Across a stop the errors are of another motion (the plunge before a
  /// contour).
  [[nodiscard]] std::vector<std::pair<double, double>> stretches(const std::vector<Node>& nodes) const;

  [[nodiscard]] const std::vector<std::uint8_t>& writable() const { return writable_; }
  /// The path segment of a move (of a move with a segment).
  [[nodiscard]] std::size_t segment_of(std::size_t move) const { return segment_of_[move]; }

 private:
  /// The node at `fraction` of a move's segment, on the programmed path at `place`.
  [[nodiscard]] Node node_on(const pred::Segment& g, double fraction, const est::PathPosition& place) const;

  const kin::Machine& m_;
  const nc::Toolpath& tp_;
  const pred::Path& path_;
  const pred::ProgrammedPath& programmed_;
  const est::IdealPath& ideal_;
  std::vector<est::PathPosition> places_;  ///< of each programmed point along the ideal path
  std::vector<std::uint8_t> writable_;     ///< emit::editable_moves()
  std::vector<std::uint8_t> splittable_;   ///< moves whose block may be copied for an inserted point
  std::vector<std::size_t> segment_of_;
};

}  // namespace ndcomp::comp
