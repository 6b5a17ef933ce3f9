#pragma once
/// The programmed geometry as the interpolator walks it: one segment per move, a curve in axis
/// space parameterised by its path length s, with the feed and the axis limits turned into
/// limits along s, and the facts the look-ahead needs at each junction.

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/kinematics/machine.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/toolpath.hpp"
#include "ndcomp/predictor/scurve.hpp"

namespace ndcomp::pred {

using kin::JointVector;

/// Share of every axis' acceleration and jerk given to the motion along the path; the rest is
/// left for the velocity steps at block junctions that the smoothing filters spread out.
inline constexpr double kPathShare = 0.5;

struct Segment {
  enum class Kind : std::uint8_t {
    kAxisLine,  ///< axes linear in s (G00, G01 without RTCP)
    kAxisArc,   ///< G02/G03 without RTCP: the plane's axes on the arc, the others linear
    kTipLine,   ///< G01 under RTCP: tool tip on the line, rotary axes linear (LinuxCNC's tool-tip kinematics)
    kTipArc,    ///< G02/G03 under RTCP
    kDwell,     ///< G04: no motion for `length` seconds
  };
  /// What s measures, which fixes what a speed along it means (a junction between segments
  /// of different measures stops).
  enum class Measure : std::uint8_t {
    kLength,      ///< mm: tool-tip length (RTCP) or combined X Y Z length
    kAngle,       ///< rad: combined rotary length (the tool tip still)
    kNormalized,  ///< rapids: s in [0, 1]
    kTime,        ///< dwell
  };
  Kind kind = Kind::kAxisLine;
  Measure measure = Measure::kLength;
  bool stop_at_end = false;  ///< exact stop, M code, mode change, end of program
  bool rapid = false;
  std::uint32_t move = 0;                                          ///< index into Toolpath::moves
  std::uint32_t line = 0;                                          ///< source line of the block (1-based)
  double length = 0;                                               ///< s runs over [0, length]
  JointVector q0 = JointVector::Zero(), q1 = JointVector::Zero();  ///< axes at the ends
  /// The tool: the length its tip lies from the spindle, and the length the controller's RTCP
  /// computes the axes with (tip kinds; H's) [mm]. A tool table's, else the machine file's.
  double tool_mm = 0, rtcp_tool_mm = 0;
  /// Tool tip at the ends, workpiece frame (tip kinds).
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), p1 = Eigen::Vector3d::Zero();
  /// Arc kinds: centre in the plane, axes of the plane, start angle, signed sweep, radii.
  double center_first = 0, center_second = 0, theta0 = 0, sweep = 0, r0 = 0, r1 = 0;
  std::uint8_t first = 0, second = 1, normal = 2;
  MotionLimits limits;  ///< along s: speed cap (feed and axes), acceleration, jerk
  /// dq/ds and d2q/ds2 at both ends [per unit of s], for the junction limits.
  JointVector tangent0 = JointVector::Zero(), tangent1 = JointVector::Zero();
  JointVector curvature0 = JointVector::Zero(), curvature1 = JointVector::Zero();
  /// Unit direction of motion in the space s measures (tool tip, linear or rotary axes) at
  /// both ends, for the corner test.
  Eigen::Vector3d direction0 = Eigen::Vector3d::Zero(), direction1 = Eigen::Vector3d::Zero();
};

/// Axes at s along a segment. Under RTCP the rotary axes move linearly (as LinuxCNC's tool-tip
/// kinematics and a type-1 tool centre point control interpolate them) and the linear axes put
/// the tool tip on its line or arc.
JointVector axes_at(const kin::Machine& m, const Segment& seg, double s);

struct Path {
  std::string file;  ///< the program's, for messages
  std::vector<Segment> segments;
  JointVector start = JointVector::Zero();  ///< axes before the first segment
};

/// Segments in path order, one at a time, so that a long program's path need not be held
/// whole: the planner reads a few thousand segments ahead, the interpolator forgets those it
/// has run.
class SegmentSource {
 public:
  virtual ~SegmentSource() = default;
  /// The next segment; false after the last.
  virtual Expected<bool> next(Segment& out) = 0;
  /// Back to the first segment (the feed repairs read the path once per pass).
  virtual void rewind() = 0;
  [[nodiscard]] virtual const JointVector& start() const = 0;  ///< axes before the first segment
  [[nodiscard]] virtual const std::string& file() const = 0;   ///< the program's, for messages
};

/// Builds the segments of a resolved program on a machine as they are read. Fails with
/// `file:line: message` for what the machine cannot do: an axis the program moves that the
/// machine lacks, a pose out of reach or beyond a limit, feed per revolution, a zero feed.
class PathBuilder final : public SegmentSource {
 public:
  PathBuilder(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m);
  Expected<bool> next(Segment& out) override;
  void rewind() override;
  [[nodiscard]] const JointVector& start() const override { return start_; }
  [[nodiscard]] const std::string& file() const override;

 private:
  /// A built segment with its largest |dq/ds| and |d2q/ds2| and its feed along s: its limits
  /// wait for the segment after it, which decides whether it stops.
  struct Pending {
    Segment segment;
    JointVector rate = JointVector::Zero(), bend = JointVector::Zero();
    double feed = 0;
  };
  /// Reads moves until one more segment is pending or the moves are over.
  Expected<bool> read();
  const nc::Program& program_;
  const nc::Toolpath& tp_;
  const kin::Machine& machine_;
  JointVector start_ = JointVector::Zero(), q_ = JointVector::Zero();
  std::size_t move_ = 0;
  std::deque<Pending> pending_;
  bool previous_stops_ = true;  ///< the segment handed out last stopped at its end
};

/// The segments of a path held whole.
class PathSegments final : public SegmentSource {
 public:
  explicit PathSegments(const Path& path) : path_(path) {}
  Expected<bool> next(Segment& out) override;
  void rewind() override { next_ = 0; }
  [[nodiscard]] const JointVector& start() const override { return path_.start; }
  [[nodiscard]] const std::string& file() const override { return path_.file; }

 private:
  const Path& path_;
  std::size_t next_ = 0;
};

/// The whole path of a resolved program (PathBuilder's segments, held).
Expected<Path> build_path(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m);

/// Tolerances of the programmed path's densification: how far a chord between two of its
/// points may stray from the segment's own geometry.
struct DensifyOptions {
  double chord_mm = 1e-4;   ///< of the tool tip (0.1 um, DESIGN.md)
  double chord_rad = 1e-6;  ///< of the tool axis (0.00006 deg; orientations are written to 0.0001 deg)
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// The programmed path as the estimator measures against it: the program's own geometry, as
/// the interpolator moves it with perfect drives (est::IdealPath runs straight between its
/// points). The tool poses (workpiece frame) of the feed moves in path order: every block's
/// end, and inside arcs and moves whose tip or tool axis is not straight (an axis-space move
/// that turns the tool, a line under RTCP that turns it) as many points as keep every chord
/// within `DensifyOptions`. Rapid moves are left out: a run of feed moves starts where the
/// rapid before it ended.
struct ProgrammedPath {
  std::vector<Eigen::Vector3d> tips, axes;
  std::vector<std::size_t> breaks;  ///< indices where a run of feed moves starts
  /// Per path segment, the index of the point it ends at (a rapid: the start of the feed run
  /// after it), or kNoPoint (a dwell, a rapid not followed by a feed move).
  std::vector<std::size_t> ends;
  static constexpr std::size_t kNoPoint = static_cast<std::size_t>(-1);
  std::vector<std::uint32_t> rapid_lines;  ///< source lines of the rapid moves, ascending
};
ProgrammedPath programmed_path(const kin::Machine& m, const Path& path, const DensifyOptions& options = {});
/// What a command says of a program whose path has no feed move (an empty file, only rapids or
/// dwells): there is nothing to measure against or to correct.
Error no_feed_moves(const std::string& file);

/// The tool a frame's moves run with (see Segment::tool_mm): a tool table's lengths, else the
/// machine file's tool length, and the Z axis shift of G43 H outside RTCP (0 without a table).
struct MoveTool {
  double length_mm = 0, rtcp_length_mm = 0, z_offset_mm = 0;
};
MoveTool move_tool(const kin::Machine& m, const nc::Frame& f);

/// Machine axes of work coordinates in frame f outside RTCP: the frame's origin added, and on
/// Z the tool length offset G43 H applies.
JointVector axes_of(const kin::Machine& m, const nc::Frame& f, const nc::AxisVector& work);
/// The work coordinates of machine axes q in frame f outside RTCP: axes_of undone.
nc::AxisVector work_of(const kin::Machine& m, const nc::Frame& f, const JointVector& q);

/// Under RTCP X Y Z program the tool tip: the tip in the machine's frame of work coordinates
/// `work` in frame f (the frame's origin added, no tool length offset), and back.
Eigen::Vector3d rtcp_tip(const nc::Frame& f, const nc::AxisVector& work);
Eigen::Vector3d rtcp_work_tip(const nc::Frame& f, const Eigen::Vector3d& tip);

/// Machine axes at a move's end: axes_of its end; under RTCP the programmed X Y Z is the tool
/// tip, so the linear axes come from inverse kinematics with the RTCP's tool length.
Expected<JointVector> move_axes(const kin::Machine& m, const nc::Toolpath& tp, const nc::Move& mv,
                                const JointVector& previous);

}  // namespace ndcomp::pred
