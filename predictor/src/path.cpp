#include "ndcomp/predictor/path.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "ndcomp/core/options.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/parser/geometry.hpp"

namespace ndcomp::pred {
namespace {

using Kind = Segment::Kind;
using Measure = Segment::Measure;

constexpr double kStillMm = 1e-9;  // below this a move does not move
constexpr double kStillRad = 1e-12;
// The densification of a curved segment: a first split every 10 deg of sweep or turn, then
// halving, at most 2^20 chords per part (0.6 nm on a 10 deg part of a 1 m radius).
constexpr double kDensifyStartRad = 0.17453292519943295;
constexpr int kDensifyDepth = 20;

bool is_arc(const nc::Move& mv) { return mv.kind == nc::MoveKind::kArcCw || mv.kind == nc::MoveKind::kArcCcw; }

/// Point of the arc (or spiral, or helix in the normal coordinate) at u in [0, 1].
void arc_point(const Segment& g, double u, double& a, double& b) {
  const double theta = g.theta0 + g.sweep * u;
  const double r = g.r0 + (g.r1 - g.r0) * u;
  a = g.center_first + r * std::cos(theta);
  b = g.center_second + r * std::sin(theta);
}

Eigen::Vector3d tip_at(const Segment& g, double u) {
  Eigen::Vector3d p = g.p0 + (g.p1 - g.p0) * u;
  if (g.kind == Kind::kTipArc) arc_point(g, u, p[g.first], p[g.second]);
  return p;
}

bool is_tip(const Segment& g) { return g.kind == Kind::kTipLine || g.kind == Kind::kTipArc; }

/// Unit direction of motion in the space s measures, at the start or the end.
Eigen::Vector3d direction(const Segment& g, bool at_end) {
  const JointVector& t = at_end ? g.tangent1 : g.tangent0;
  Eigen::Vector3d d;
  if (is_tip(g) && g.measure == Measure::kLength) {
    const double u = at_end ? 1.0 : 0.0, h = 1e-6;
    d = tip_at(g, std::min(1.0, u + h)) - tip_at(g, std::max(0.0, u - h));
  } else {
    d = g.measure == Measure::kAngle ? Eigen::Vector3d(t.tail<3>()) : Eigen::Vector3d(t.head<3>());
  }
  const double n = d.norm();
  return n > 0 ? Eigen::Vector3d(d / n) : d;
}

/// Limits along s: every axis within its velocity, and within `share` of its acceleration and
/// jerk, counting the curvature terms q'' v^2 and 3 q'' v a.
/// `rate`, `bend`: the largest |dq/ds|, |d2q/ds2| of each axis along the segment; `feed`: the
/// programmed feed as a speed along s.
Expected<MotionLimits> limits_along(const kin::Machine& m, const JointVector& rate, const JointVector& bend,
                                    double feed, double share) {
  double v = feed, a = std::numeric_limits<double>::infinity(), jerk = a;
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (!m.has_axis[k]) continue;
    const kin::AxisLimits& l = m.limits[k];
    if (rate[k] > 0) v = std::min(v, l.velocity / rate[k]);
    if (bend[k] > 0) v = std::min(v, std::sqrt(0.5 * share * l.acceleration / bend[k]));
  }
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (!m.has_axis[k]) continue;
    const kin::AxisLimits& l = m.limits[k];
    const double jerk_share = bend[k] > 0 ? 0.5 * share * l.jerk : share * l.jerk;
    if (rate[k] > 0) {
      a = std::min(a, (share * l.acceleration - bend[k] * v * v) / rate[k]);
      jerk = std::min(jerk, jerk_share / rate[k]);
    }
    if (bend[k] > 0) a = std::min(a, 0.5 * share * l.jerk / (3 * bend[k] * v));
  }
  if (!(v > 0) || !std::isfinite(v) || !(a > 0) || !(jerk > 0)) {
    return Error{"no feed is possible on this move within the axis limits"};
  }
  return MotionLimits{v, a, jerk};
}

}  // namespace

JointVector axes_at(const kin::Machine& m, const Segment& g, double s) {
  if (s == 0) return g.q0;
  if (s == g.length) return g.q1;
  const double u = g.length > 0 ? s / g.length : 0;
  JointVector q = g.q0 + (g.q1 - g.q0) * u;  // also the rotary hint under RTCP
  switch (g.kind) {
    case Kind::kAxisLine:
    case Kind::kDwell:
      return q;
    case Kind::kAxisArc:
      arc_point(g, u, q[g.first], q[g.second]);
      return q;
    case Kind::kTipLine:
    case Kind::kTipArc:
      return kin::with_tip(m, q, tip_at(g, u), g.rtcp_tool_mm);  // the rotary axes linear, as q has them
  }
  return q;
}

namespace {

/// Poses of a segment at parameters u in [0, 1] of its length, for its densification.
struct SegmentPoses {
  const kin::Machine& m;
  const Segment& g;
  [[nodiscard]] kin::ToolPose at(double u) const { return kin::forward(m, axes_at(m, g, u * g.length), g.tool_mm); }
};

/// Whether the chord between poses a and b (at u0, u1) stays within the tolerances of the
/// segment's own path, judged at its quarter points (the midpoint alone would miss a deviation
/// symmetric about it).
bool chord_holds(const SegmentPoses& poses, double u0, double u1, const kin::ToolPose& a, const kin::ToolPose& b,
                 const DensifyOptions& o) {
  for (const double w : {0.25, 0.5, 0.75}) {
    const kin::ToolPose exact = poses.at(u0 + w * (u1 - u0));
    const Eigen::Vector3d tip = a.tip + w * (b.tip - a.tip);
    const Eigen::Vector3d axis = (a.axis + w * (b.axis - a.axis)).normalized();
    if ((exact.tip - tip).norm() > o.chord_mm) return false;
    if (std::atan2(exact.axis.cross(axis).norm(), exact.axis.dot(axis)) > o.chord_rad) return false;
  }
  return true;
}

/// Adds the poses after a (at u0) up to b (at u1) that keep every chord within the tolerances.
void densify(const SegmentPoses& poses, double u0, double u1, const kin::ToolPose& a, const kin::ToolPose& b,
             const DensifyOptions& o, int depth, std::vector<kin::ToolPose>& out) {
  if (depth >= kDensifyDepth || chord_holds(poses, u0, u1, a, b, o)) {
    out.push_back(b);
    return;
  }
  const double mid = 0.5 * (u0 + u1);
  const kin::ToolPose m = poses.at(mid);
  densify(poses, u0, mid, a, m, o, depth + 1, out);
  densify(poses, mid, u1, m, b, o, depth + 1, out);
}

/// Whether a segment's tool tip runs straight and its tool axis stays (then its end alone is
/// exact): a line under RTCP that does not turn the tool, a line of the linear axes alone.
bool straight(const Segment& g) {
  return (g.kind == Kind::kTipLine || g.kind == Kind::kAxisLine) &&
         (g.q1 - g.q0).tail<3>().cwiseAbs().maxCoeff() < kStillRad;
}

}  // namespace

Error no_feed_moves(const std::string& file) {
  return Error::at(file, {}, "the program has no feed moves: no path to measure against or to correct");
}

ProgrammedPath programmed_path(const kin::Machine& m, const Path& path, const DensifyOptions& options) {
  require_valid(options, "DensifyOptions");
  ProgrammedPath out;
  kin::ToolPose last = kin::forward(m, path.start, path.segments.empty() ? m.tool_length_mm : path.segments[0].tool_mm);
  bool in_feed_run = false;
  auto add = [&](const kin::ToolPose& pose) {
    out.tips.push_back(pose.tip);
    out.axes.push_back(pose.axis);
  };
  out.ends.assign(path.segments.size(), ProgrammedPath::kNoPoint);
  std::size_t last_rapid = ProgrammedPath::kNoPoint;
  std::vector<kin::ToolPose> poses;
  for (std::size_t i = 0; i < path.segments.size(); ++i) {
    const Segment& g = path.segments[i];
    if (g.kind == Kind::kDwell || g.length <= 0) continue;
    if (g.rapid) {
      out.rapid_lines.push_back(g.line);
      last = kin::forward(m, g.q1, g.tool_mm);
      in_feed_run = false;
      last_rapid = i;
      continue;
    }
    if (!in_feed_run) {
      out.breaks.push_back(out.tips.size());
      if (last_rapid != ProgrammedPath::kNoPoint) out.ends[last_rapid] = out.tips.size();
      add(last);
      in_feed_run = true;
    }
    const kin::ToolPose end = kin::forward(m, g.q1, g.tool_mm);
    poses.clear();
    if (straight(g)) {
      poses.push_back(end);
    } else {
      // A first split into parts of at most kDensifyStartRad of sweep or turn, so that the
      // quarter-point test never meets a part that comes back on itself.
      const bool arc = g.kind == Kind::kAxisArc || g.kind == Kind::kTipArc;
      const double turn = (g.q1 - g.q0).tail<3>().cwiseAbs().maxCoeff();
      const double swept = std::max(arc ? std::fabs(g.sweep) : 0.0, turn);
      const int parts = std::max(1, static_cast<int>(std::ceil(swept / kDensifyStartRad)));
      const SegmentPoses exact{m, g};
      kin::ToolPose from = last;
      for (int k = 1; k <= parts; ++k) {
        const kin::ToolPose to = k == parts ? end : exact.at(static_cast<double>(k) / parts);
        densify(exact, static_cast<double>(k - 1) / parts, static_cast<double>(k) / parts, from, to, options, 0, poses);
        from = to;
      }
    }
    for (const kin::ToolPose& pose : poses) add(pose);
    last = poses.back();
    out.ends[i] = out.tips.size() - 1;
  }
  std::sort(out.rapid_lines.begin(), out.rapid_lines.end());
  out.rapid_lines.erase(std::unique(out.rapid_lines.begin(), out.rapid_lines.end()), out.rapid_lines.end());
  return out;
}

MoveTool move_tool(const kin::Machine& m, const nc::Frame& f) {
  MoveTool t;
  t.length_mm = std::isnan(f.tool_length_mm) ? m.tool_length_mm : f.tool_length_mm;
  // LinuxCNC's tool-tip kinematics and G43.4 compute with H's length (0 under G49).
  t.rtcp_length_mm = std::isnan(f.tool_offset_mm) ? m.tool_length_mm : f.tool_offset_mm;
  t.z_offset_mm = std::isnan(f.tool_offset_mm) ? 0.0 : m.z_away_sign * f.tool_offset_mm;
  return t;
}

JointVector axes_of(const kin::Machine& m, const nc::Frame& f, const nc::AxisVector& work) {
  JointVector q;
  for (int i = 0; i < kin::kAxisCount; ++i) q[i] = work[i] + f.origin[i];
  q[kin::kZ] += move_tool(m, f).z_offset_mm;
  return q;
}

nc::AxisVector work_of(const kin::Machine& m, const nc::Frame& f, const JointVector& q) {
  nc::AxisVector work;
  for (int i = 0; i < kin::kAxisCount; ++i) work[i] = q[i] - f.origin[i];
  work[kin::kZ] -= move_tool(m, f).z_offset_mm;
  return work;
}

Eigen::Vector3d rtcp_tip(const nc::Frame& f, const nc::AxisVector& work) {
  return {work[kin::kX] + f.origin[kin::kX], work[kin::kY] + f.origin[kin::kY], work[kin::kZ] + f.origin[kin::kZ]};
}

Eigen::Vector3d rtcp_work_tip(const nc::Frame& f, const Eigen::Vector3d& tip) {
  return {tip.x() - f.origin[kin::kX], tip.y() - f.origin[kin::kY], tip.z() - f.origin[kin::kZ]};
}

Expected<JointVector> move_axes(const kin::Machine& m, const nc::Toolpath& tp, const nc::Move& mv,
                                const JointVector& previous) {
  const nc::Frame& f = tp.frames[mv.frame];
  if (mv.tool_length != nc::ToolLength::kRtcp) return axes_of(m, f, mv.end);
  JointVector q;
  for (int i = 0; i < kin::kAxisCount; ++i) q[i] = mv.end[i] + f.origin[i];
  kin::ToolPose target = kin::forward(m, q);  // the tool axis of the programmed rotary axes
  target.tip = rtcp_tip(f, mv.end);
  JointVector hint = previous;
  for (int j : m.rotary_axes) {
    if (j >= 0) hint[j] = q[j];
  }
  kin::InverseOptions o;
  o.check_limits = false;
  o.tool_length_mm = move_tool(m, f).rtcp_length_mm;
  auto sol = kin::inverse(m, target, hint, o);
  if (!sol) return sol.failure();
  q.head<3>() = sol->q.head<3>();  // the rotary axes stay exactly as programmed
  return q;
}

PathBuilder::PathBuilder(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m)
    : program_(program), tp_(tp), machine_(m) {
  start_ = axes_of(m, tp.frames[0], tp.start);
  q_ = start_;
}

const std::string& PathBuilder::file() const { return program_.file; }

void PathBuilder::rewind() {
  q_ = start_;
  move_ = 0;
  pending_.clear();
  previous_stops_ = true;
}

Expected<bool> PathBuilder::next(Segment& out) {
  if (move_ == 0) {
    for (int i = 0; i < kin::kAxisCount; ++i) {
      if ((tp_.axes_used >> i & 1) && !machine_.has_axis[i]) {
        return Error::at(
            program_.file, {},
            fmt::format("the program moves {}, which machine {} does not have", kin::kAxisLetters[i], machine_.name));
      }
    }
  }
  while (pending_.size() < 2 && move_ < tp_.moves.size()) {
    if (auto r = read(); !r) return r.failure();
  }
  if (pending_.empty()) return false;
  Pending& p = pending_.front();
  Segment& g = p.segment;
  if (pending_.size() == 1) g.stop_at_end = true;  // the end of the program
  if (g.kind != Kind::kDwell) {
    // A segment that starts and ends at rest has no junction to leave room for.
    const bool alone = g.stop_at_end && previous_stops_;
    auto l = limits_along(machine_, p.rate, p.bend, p.feed, alone ? 1.0 : kPathShare);
    if (!l) return Error::at(program_.file, {g.line, 0}, l.error());
    g.limits = *l;
  }
  previous_stops_ = g.stop_at_end;
  out = std::move(g);
  pending_.pop_front();
  return true;
}

Expected<bool> PathBuilder::read() {
  const nc::Program& program = program_;
  const nc::Toolpath& tp = tp_;
  const kin::Machine& m = machine_;
  auto move_error = [&](const nc::Move& mv, std::string message) {
    return Error::at(program.file, {program.blocks[mv.block].line, 0}, std::move(message));
  };
  for (; move_ < tp.moves.size(); ++move_) {
    const std::size_t i = move_;
    const nc::Move& mv = tp.moves[i];
    Segment g;
    g.move = static_cast<std::uint32_t>(i);
    g.line = program.blocks[mv.block].line;
    g.q0 = q_;
    const MoveTool tool = move_tool(m, tp.frames[mv.frame]);
    g.tool_mm = tool.length_mm;
    g.rtcp_tool_mm = tool.rtcp_length_mm;
    if (mv.kind == nc::MoveKind::kDwell) {
      g.kind = Kind::kDwell;
      g.measure = Measure::kTime;
      g.length = mv.feed;
      g.q1 = q_;
      g.stop_at_end = true;
      if (!pending_.empty()) pending_.back().segment.stop_at_end = true;
      if (g.length > 0) {
        pending_.push_back({g, {}, {}, 0});
        ++move_;
        return true;
      }
      continue;
    }
    if (mv.feed_mode == nc::FeedMode::kPerRevolution && mv.kind != nc::MoveKind::kRapid) {
      return move_error(mv,
                        "feed per revolution (G95) needs the spindle speed, which the predictor does not model; "
                        "program G94 or G93");
    }
    auto end = move_axes(m, tp, mv, q_);
    if (!end) return move_error(mv, end.error());
    g.q1 = *end;
    if (auto v = m.limit_violation(g.q1)) return move_error(mv, *v);
    const bool rtcp = mv.tool_length == nc::ToolLength::kRtcp;
    g.rapid = mv.kind == nc::MoveKind::kRapid;
    const JointVector dq = g.q1 - g.q0;
    const double linear = dq.head<3>().norm(), rotary = dq.tail<3>().norm();
    if (rtcp && !g.rapid) {
      const kin::ToolPose a = kin::forward(m, g.q0, g.rtcp_tool_mm), b = kin::forward(m, g.q1, g.rtcp_tool_mm);
      g.kind = is_arc(mv) ? Kind::kTipArc : Kind::kTipLine;
      g.p0 = a.tip;
      g.p1 = b.tip;
    } else {
      g.kind = is_arc(mv) && !g.rapid ? Kind::kAxisArc : Kind::kAxisLine;
    }
    if (is_arc(mv) && !g.rapid) {
      const nc::Arc& arc = tp.arcs[mv.arc];
      const nc::PlaneAxes pa = nc::plane_axes(mv.plane);
      const nc::Frame& f = tp.frames[mv.frame];
      g.first = static_cast<std::uint8_t>(pa.first);
      g.second = static_cast<std::uint8_t>(pa.second);
      g.normal = static_cast<std::uint8_t>(pa.normal);
      g.center_first = arc.center[pa.first] + f.origin[pa.first];
      g.center_second = arc.center[pa.second] + f.origin[pa.second];
      const Eigen::Vector3d start = g.kind == Kind::kTipArc ? g.p0 : Eigen::Vector3d(g.q0.head<3>());
      g.theta0 = std::atan2(start[pa.second] - g.center_second, start[pa.first] - g.center_first);
      const double sweep = nc::arc_sweep_rad(tp, i);
      g.sweep = mv.kind == nc::MoveKind::kArcCcw ? sweep : -sweep;
      g.r0 = arc.start_radius_mm;
      g.r1 = arc.end_radius_mm;
    }
    // What s measures and how long it is.
    const bool tip = is_tip(g);
    const double tip_length = g.kind == Kind::kTipArc || g.kind == Kind::kAxisArc
                                  ? nc::move_length_mm(tp, i)
                                  : (tip ? (g.p1 - g.p0).norm() : linear);
    if (g.rapid) {
      if (linear < kStillMm && rotary < kStillRad) continue;
      g.measure = Measure::kNormalized;
      g.length = 1;
    } else if (tip_length >= kStillMm) {
      g.measure = Measure::kLength;
      g.length = tip_length;
    } else if (rotary >= kStillRad) {
      g.measure = Measure::kAngle;
      g.length = rotary;
    } else {
      continue;  // nothing moves
    }
    // The programmed feed as a speed along s.
    double feed_speed = std::numeric_limits<double>::infinity();
    if (!g.rapid) {
      if (!(mv.feed > 0)) return move_error(mv, "feed move without a feed");
      if (mv.feed_mode == nc::FeedMode::kInverseTime) {
        feed_speed = g.length * mv.feed;  // the block takes 1/F minutes
      } else {
        // G94: mm/min along the tool tip or the linear axes; deg/min when only angles move.
        feed_speed = g.measure == Measure::kAngle ? mv.feed * units::kRadPerDeg : mv.feed;
      }
    }
    // No block in less than the controller's block time: the feed is lowered on shorter ones.
    if (m.interpolator.block_time_s > 0) feed_speed = std::min(feed_speed, g.length / m.interpolator.block_time_s);
    // Axis derivatives along s, sampled (exact for axis lines).
    JointVector d_max = JointVector::Zero(), c_max = JointVector::Zero();
    if (g.kind == Kind::kAxisLine) {
      g.tangent0 = g.tangent1 = dq / g.length;
      d_max = g.tangent0.cwiseAbs();
    } else {
      const int n = 4 + static_cast<int>(
                            std::ceil(std::fabs(g.sweep) / (std::numbers::pi / 8) + rotary / (std::numbers::pi / 16)));
      const double eps = std::max(1e-6, 1e-3 * g.length);
      for (int j = 0; j <= n; ++j) {
        const double s = g.length * j / n;
        const JointVector a = axes_at(m, g, s - eps), b = axes_at(m, g, s + eps);
        const JointVector c = axes_at(m, g, s);
        if (auto v = m.limit_violation(c)) return move_error(mv, *v);
        const JointVector d1 = (b - a) / (2 * eps), d2 = (b - 2 * c + a) / (eps * eps);
        d_max = d_max.cwiseMax(d1.cwiseAbs());
        c_max = c_max.cwiseMax(d2.cwiseAbs());
        if (j == 0) {
          g.tangent0 = d1;
          g.curvature0 = d2;
        }
        if (j == n) {
          g.tangent1 = d1;
          g.curvature1 = d2;
        }
      }
      d_max *= 1.02;  // the largest value may fall between samples
      c_max *= 1.02;
    }
    g.direction0 = direction(g, false);
    g.direction1 = direction(g, true);
    g.stop_at_end = (mv.flags & (nc::kExactStop | nc::kStopAfter)) != 0 || g.rapid;
    if (!pending_.empty()) {
      Segment& p = pending_.back().segment;
      const nc::Move& pm = tp.moves[p.move];
      if (g.rapid || p.measure != g.measure || is_tip(p) != tip || pm.feed_mode != mv.feed_mode ||
          pm.frame != mv.frame || ((pm.flags | mv.flags) & nc::kMachineCoords) ||
          p.direction1.dot(g.direction0) < std::cos(m.interpolator.corner_angle_rad)) {
        p.stop_at_end = true;
      }
    }
    q_ = g.q1;
    pending_.push_back({g, d_max, c_max, feed_speed});
    ++move_;
    return true;
  }
  return false;
}

Expected<bool> PathSegments::next(Segment& out) {
  if (next_ >= path_.segments.size()) return false;
  out = path_.segments[next_++];
  return true;
}

Expected<Path> build_path(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m) {
  PathBuilder builder(program, tp, m);
  Path path{program.file, {}, builder.start()};
  path.segments.reserve(tp.moves.size());
  Segment g;
  for (;;) {
    auto more = builder.next(g);
    if (!more) return more.failure();
    if (!*more) return path;
    path.segments.push_back(std::move(g));
  }
}

std::optional<std::string> DensifyOptions::invalid() const {
  // Finer than 1e-7 mm the densified path would hold billions of points for a metre of cut.
  if (!(chord_mm >= 1e-7 && chord_mm <= 1)) return out_of_range("chord_mm", chord_mm, "in [1e-7, 1]");
  if (!(chord_rad >= 1e-9 && chord_rad <= 0.1)) return out_of_range("chord_rad", chord_rad, "in [1e-9, 0.1]");
  return std::nullopt;
}

}  // namespace ndcomp::pred
