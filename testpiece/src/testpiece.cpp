#include "ndcomp/testpiece/testpiece.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "ndcomp/core/options.hpp"
#include "ndcomp/core/text.hpp"
#include "ndcomp/core/units.hpp"

namespace ndcomp::testpiece {
namespace {

constexpr double kPi = std::numbers::pi;
using Eigen::Vector3d;

/// Distance of point p from the chord a-b.
double chord_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d d = b - a;
  const double len2 = d.squaredNorm();
  if (len2 == 0) return (p - a).norm();
  const double t = std::clamp((p - a).dot(d) / len2, 0.0, 1.0);
  return (p - (a + t * d)).norm();
}

void subdivide(const TestPiece& piece, const CurvePoint& a, const CurvePoint& b, double tol, int depth,
               std::vector<CurvePoint>& out) {
  constexpr int kProbes = 16;
  double worst = 0;
  for (int k = 1; k < kProbes; ++k) {
    const double u = a.u + (b.u - a.u) * k / kProbes;
    worst = std::max(worst, chord_distance(piece.at(u).tip, a.pose.tip, b.pose.tip));
  }
  if (worst <= tol || depth > 40) {
    out.push_back(b);
    return;
  }
  const double um = 0.5 * (a.u + b.u);
  const CurvePoint m{um, piece.at(um)};
  subdivide(piece, a, m, tol, depth + 1, out);
  subdivide(piece, m, b, tol, depth + 1, out);
}

std::string number(double v, int decimals) {
  std::string s;
  append_fixed(s, v, decimals);
  return s;
}

}  // namespace

TestPiece s_path() {
  TestPiece p;
  p.name = "s-path";
  p.description =
      "S-shaped ruled wall 180 mm x 30 mm, top guide curve in z = 30 + 0.1 x shifted "
      "15 cos(pi u) across the tangent; tool tip on the bottom curve";
  p.at = [](double u) {
    constexpr double kLength = 180, kAmplitude = 30, kHeight = 30, kLean = 15, kSlope = 0.1;
    const Vector3d bottom(kLength * (u - 0.5), kAmplitude * std::sin(2 * kPi * u), 0);
    const Vector3d tangent(kLength, kAmplitude * 2 * kPi * std::cos(2 * kPi * u), 0);
    const Vector3d across = Vector3d(-tangent.y(), tangent.x(), 0).normalized();
    Vector3d top = bottom + kLean * std::cos(kPi * u) * across;
    top.z() = kHeight + kSlope * top.x();
    kin::ToolPose pose;
    pose.tip = bottom;
    pose.axis = (top - bottom).normalized();
    return pose;
  };
  return p;
}

TestPiece butterfly() {
  TestPiece p;
  p.name = "butterfly";
  p.description =
      "butterfly curve 10 (sin t, cos t)(e^cos t - 2 cos 4t), tilted 10 deg about x; "
      "tool axis of the ab-table at A = 20 sin(2 pi u), B = 20 cos(2 pi u) deg";
  // The tool axis comes from the default machine's chain, not from a printed formula.
  const kin::Machine ab = *kin::load_machine(kin::kDefaultMachine).machine;
  p.at = [ab](double u) {
    const double t = 2 * kPi * u;
    const double r = 10 * (std::exp(std::cos(t)) - 2 * std::cos(4 * t));
    const Vector3d flat(r * std::sin(t), r * std::cos(t), 0);
    const double tilt = units::deg_to_rad(10);
    kin::ToolPose pose;
    pose.tip = Vector3d(flat.x(), flat.y() * std::cos(tilt), flat.y() * std::sin(tilt));
    kin::JointVector q = kin::JointVector::Zero();
    q[kin::kA] = units::deg_to_rad(20) * std::sin(t);
    q[kin::kB] = units::deg_to_rad(20) * std::cos(t);
    pose.axis = kin::forward(ab, q).axis;
    return pose;
  };
  return p;
}

std::vector<CurvePoint> sample(const TestPiece& piece, double chord_tolerance_mm) {
  constexpr int kStartSpans = 64;  // coarse enough to be refined, fine enough not to miss a loop
  std::vector<CurvePoint> out;
  out.push_back({0.0, piece.at(0.0)});
  for (int i = 1; i <= kStartSpans; ++i) {
    const double u = static_cast<double>(i) / kStartSpans;
    const CurvePoint a = out.back();
    subdivide(piece, a, {u, piece.at(u)}, chord_tolerance_mm, 0, out);
  }
  return out;
}

namespace {
/// The pose `clearance_mm` up its tool axis: where the approach starts and the retract ends.
kin::ToolPose lifted_by(const kin::ToolPose& pose, double clearance_mm) {
  kin::ToolPose p = pose;
  p.tip += clearance_mm * pose.axis;
  return p;
}
}  // namespace

std::vector<kin::ToolPose> design_path(const TestPiece& piece, double clearance_mm, double chord_tolerance_mm) {
  const std::vector<CurvePoint> points = sample(piece, chord_tolerance_mm);
  std::vector<kin::ToolPose> out{lifted_by(points.front().pose, clearance_mm)};
  for (const CurvePoint& p : points) out.push_back(p.pose);
  out.push_back(lifted_by(points.back().pose, clearance_mm));
  return out;
}

Expected<std::string> program(const TestPiece& piece, const kin::Machine& machine, const ProgramOptions& o) {
  require_valid(o, "ProgramOptions");
  const std::vector<CurvePoint> points = sample(piece, o.chord_tolerance_mm);
  const int r1 = machine.rotary_axes[0], r2 = machine.rotary_axes[1];
  std::vector<kin::JointVector> joints;
  joints.reserve(points.size() + 2);
  kin::JointVector previous = kin::JointVector::Zero();
  auto solve = [&](const kin::ToolPose& pose, double u) -> std::optional<std::string> {
    auto s = kin::inverse(machine, pose, previous);
    if (!s) return fmt::format("{} at u = {:.6f} on {}: {}", piece.name, u, machine.name, s.error());
    previous = s->q;
    joints.push_back(s->q);
    return std::nullopt;
  };
  auto lifted = [&](const kin::ToolPose& pose) { return lifted_by(pose, o.clearance_mm); };
  // Start the rotary axes at the nearest turn to zero: solve the first point from zero.
  if (auto e = solve(lifted(points.front().pose), 0)) return Error{*e};
  for (const auto& pt : points) {
    if (auto e = solve(pt.pose, pt.u)) return Error{*e};
  }
  if (auto e = solve(lifted(points.back().pose), 1)) return Error{*e};

  // A comment cannot hold parentheses: the description's become brackets.
  std::string description = piece.description;
  std::replace(description.begin(), description.end(), '(', '[');
  std::replace(description.begin(), description.end(), ')', ']');
  std::string out;
  const char l1 = kin::kAxisLetters[r1], l2 = kin::kAxisLetters[r2];
  append_format(out, "%0001\n");
  append_format(out, "(ndcomp {} testpiece {}: {})\n", o.tool_version, piece.name, description);
  append_format(out,
                "(machine {}, tool length {:.3f} mm, {} mode, feed {:.1f} mm/min, chord "
                "tolerance {:.4f} mm, {} points)\n",
                machine.name, machine.tool_length_mm, o.rtcp ? "RTCP G43.4" : "axis G93", o.feed_mm_per_min,
                o.chord_tolerance_mm, points.size());
  append_format(out, "G21 G90 G17 G54 G40 G49 G80\n");
  auto words = [&](const kin::JointVector& q, const kin::ToolPose& pose) {
    std::string w;
    if (o.rtcp) {
      append_format(w, "X{} Y{} Z{}", number(pose.tip.x(), kLinearDecimals), number(pose.tip.y(), kLinearDecimals),
                    number(pose.tip.z(), kLinearDecimals));
    } else {
      append_format(w, "X{} Y{} Z{}", number(q[kin::kX], kLinearDecimals), number(q[kin::kY], kLinearDecimals),
                    number(q[kin::kZ], kLinearDecimals));
    }
    append_format(w, " {}{} {}{}", l1, number(units::rad_to_deg(q[r1]), kRotaryDecimals), l2,
                  number(units::rad_to_deg(q[r2]), kRotaryDecimals));
    return w;
  };
  const kin::ToolPose start = lifted(points.front().pose), end = lifted(points.back().pose);
  if (o.rtcp) append_format(out, "G43.4 H1\n");
  append_format(out, "G94 G00 {}\n", words(joints.front(), start));
  append_format(out, "G01 {} F{:.1f}\n", words(joints[1], points.front().pose), o.feed_mm_per_min);
  if (!o.rtcp) append_format(out, "G93\n");
  for (std::size_t i = 1; i < points.size(); ++i) {
    const double length = (points[i].pose.tip - points[i - 1].pose.tip).norm();
    if (o.rtcp) {
      append_format(out, "G01 {}\n", words(joints[i + 1], points[i].pose));
    } else {
      // Inverse time: the block takes length / feed minutes, F = feed / length [1/min].
      append_format(out, "G01 {} F{:.3f}\n", words(joints[i + 1], points[i].pose),
                    o.feed_mm_per_min / std::max(length, 1e-9));
    }
  }
  append_format(out, "G94 G01 {} F{:.1f}\n", words(joints.back(), end), o.feed_mm_per_min);
  if (o.rtcp) append_format(out, "G49\n");
  append_format(out, "M30\n%\n");
  return out;
}

namespace {

/// The sweeps' feeds as shares of the axis' velocity limit. At 15 / 40 / 80 % identify fitted the
/// ab-table's A inertia 3.2 % off (claiming 0.013 %); at 20 / 50 / 100 % within 0.17 %.
constexpr std::array<double, 3> kFeedShares{0.2, 0.5, 1.0};

/// One axis' part of the excitation: its centre and stroke, in file units (mm, deg).
struct Stroke {
  int axis = 0;
  double centre = 0, amplitude = 0;
  double velocity = 0;  ///< limit, per min
};

Stroke stroke_of(const kin::Machine& m, int a) {
  const kin::AxisLimits& l = m.limits[static_cast<std::size_t>(a)];
  const bool rotary = kin::is_rotary(a);
  const double unit = rotary ? units::rad_to_deg(1.0) : 1.0;
  Stroke s;
  s.axis = a;
  s.velocity = l.velocity * unit * 60;
  // No sweep longer than about 3 s at its slowest feed (a slow machine's excitation would
  // otherwise take minutes per cycle: 286 s on the 20 mm/s xyzac-trt).
  s.amplitude = std::min(rotary ? 30.0 : 40.0, kFeedShares[0] * l.velocity * unit * 3);
  if (l.continuous) return s;
  const double lo = l.min * unit, hi = l.max * unit;
  s.amplitude = std::min(s.amplitude, 0.4 * (hi - lo) / 2);
  s.centre = lo + s.amplitude <= 0 && 0 <= hi - s.amplitude ? 0.0 : (lo + hi) / 2;
  return s;
}

}  // namespace

Expected<std::string> excitation(const kin::Machine& machine, const ExcitationOptions& options) {
  require_valid(options, "ExcitationOptions");
  std::vector<Stroke> strokes;
  for (int a = 0; a < kin::kAxisCount; ++a) {
    if (machine.has_axis[a]) strokes.push_back(stroke_of(machine, a));
  }
  if (strokes.empty()) return Error{fmt::format("machine {} has no axis", machine.name)};
  auto word = [](const Stroke& s, double value) { return fmt::format("{}{:.4f}", kin::kAxisLetters[s.axis], value); };
  std::string centre, cycle;
  for (const Stroke& s : strokes) centre += fmt::format(" {}", word(s, s.centre));
  for (const Stroke& s : strokes) {
    const double a = s.amplitude, reversal = 0.05 * a;
    for (const double share : kFeedShares) {
      const double feed = share * s.velocity;
      cycle += fmt::format("G01 {} F{:.1f}\n", word(s, s.centre + a), feed);
      cycle += fmt::format("G01 {}\n", word(s, s.centre - a));
      cycle += fmt::format("G01 {}\n", word(s, s.centre - a + reversal));
      cycle += fmt::format("G01 {}\n", word(s, s.centre - a));
    }
    cycle += fmt::format("G01 {} F{:.1f}\n", word(s, s.centre), 0.4 * s.velocity);
  }
  // All axes together: half their strokes, alternately up and down, and back; the feed that of
  // the slowest axis at 40 % (a combined move's feed is its length's, so each axis stays within).
  std::string out_words;
  double slowest = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < strokes.size(); ++k) {
    const Stroke& s = strokes[k];
    out_words += fmt::format(" {}", word(s, s.centre + (k % 2 == 0 ? 0.5 : -0.5) * s.amplitude));
    slowest = std::min(slowest, 0.4 * s.velocity);
  }
  cycle += fmt::format("G01{} F{:.1f}\nG01{}\n", out_words, slowest, centre);
  std::string text =
      fmt::format("(ndcomp {} testpiece excitation: machine {}, {} cycle{}{})\n", options.tool_version, machine.name,
                  options.cycles, options.cycles == 1 ? "" : "s",
                  options.cycle_s > 0 ? fmt::format(" of {:.1f} s of motion each", options.cycle_s) : "");
  text += fmt::format("G21 G90 G94 G17 G40 G49 G80\nG00{}\n", centre);
  for (int c = 0; c < options.cycles; ++c) text += cycle;
  return text + "M30\n";
}

std::optional<std::string> ProgramOptions::invalid() const {
  if (!(feed_mm_per_min > 0)) return out_of_range("feed_mm_per_min", feed_mm_per_min, "> 0");
  if (!(chord_tolerance_mm >= 1e-6 && chord_tolerance_mm <= 1)) {
    return out_of_range("chord_tolerance_mm", chord_tolerance_mm, "in [1e-6, 1]");
  }
  if (!(clearance_mm >= 0)) return out_of_range("clearance_mm", clearance_mm, ">= 0");
  return std::nullopt;
}

std::optional<std::string> ExcitationOptions::invalid() const {
  if (cycles < 1) return out_of_range("cycles", cycles, ">= 1");
  if (!(cycle_s >= 0)) return out_of_range("cycle_s", cycle_s, ">= 0");
  return std::nullopt;
}

}  // namespace ndcomp::testpiece
