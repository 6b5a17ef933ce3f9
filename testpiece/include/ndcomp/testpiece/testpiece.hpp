#pragma once
/// The two test pieces of the paper as parametric curves, their sampling into NC blocks within
/// a chord tolerance, and the NC program that machines them (`ndcomp testpiece`).

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/kinematics/kinematics.hpp"

namespace ndcomp::testpiece {

/// A point of a test piece at curve parameter u in [0, 1]: tool tip [mm] and tool axis (unit,
/// tip -> spindle) in the workpiece frame.
struct CurvePoint {
  double u = 0;
  kin::ToolPose pose;
};

struct TestPiece {
  std::string name;
  std::string description;  ///< one line, for the program header
  std::function<kin::ToolPose(double u)> at;
};

/// S-path: the flank path of an S-shaped ruled wall in the spirit of ISO 10791-7 annex A (the
/// standard's data are not public; this is ndcomp's own parametric definition, README):
/// bottom guide curve in z = 0, x = 180 (u - 1/2), y = 30 sin(2 pi u); the top guide curve
/// lies 30 mm above it in the plane z = 30 + 0.1 x, shifted across the local tangent by
/// 15 cos(pi u), so the projections cross at u = 1/2 and the ruling leans from one side
/// through vertical to the other. Tool tip on the bottom curve, tool axis along the ruling.
TestPiece s_path();

/// B-path: the butterfly curve x = 10 sin t (e^cos t - 2 cos 4t), y = 10 cos t (...),
/// t = 2 pi u (58 mm by 49 mm, curvature changing strongly), tilted 10 deg about x out of
/// the XY plane; the tool axis is that of the ab-table chain at A = 20 deg sin(2 pi u),
/// B = 20 deg cos(2 pi u) (PAPER.md: w T = 2 pi over the whole path).
TestPiece butterfly();

/// Samples u in [0, 1] so that the tool tip path between consecutive samples deviates from
/// their chord by at most chord_tolerance_mm (adaptive bisection, checked at 16 interior points
/// of every span).
std::vector<CurvePoint> sample(const TestPiece& piece, double chord_tolerance_mm);

struct ProgramOptions {
  bool rtcp = false;                ///< G43.4 tool-tip program instead of axis coordinates
  double feed_mm_per_min = 1000.0;  ///< tool tip feed
  double chord_tolerance_mm = 0.001;
  double clearance_mm = 20.0;  ///< approach and retract along the tool axis
  std::string tool_version;    ///< for the header comment
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// The HNC-style program (% header, G21 G90 G17 G54, M30). Axis mode: inverse kinematics of
/// every point on `machine`, G93 inverse-time feeds so the tool tip moves at the feed.
/// RTCP mode: tool-tip X Y Z with the rotary words of the same inverse kinematics under
/// G43.4 and G94. Fails when a point is out of the machine's reach or limits.
Expected<std::string> program(const TestPiece& piece, const kin::Machine& machine, const ProgramOptions& options);

/// The poses a program of the piece cuts along, as its design (`testpiece --write-ideal`, for
/// `--ideal`): the plunge from the clearance point along the tool axis, the curve sampled within
/// `chord_tolerance_mm`, the retract.
std::vector<kin::ToolPose> design_path(const TestPiece& piece, double clearance_mm, double chord_tolerance_mm);

/// The identification program of a machine (`ndcomp testpiece excitation`, for `identify`):
/// every axis it has, one at a time, back and forth about a centre at 20 %, 50 % and 100 % of
/// the axis' velocity limit, each sweep ended by a short reversal (5 % of the stroke: the
/// friction and backlash at a standstill), then all axes together; `cycles` times. The stroke
/// is 40 mm (30 deg) each way, less where the limits are narrower (40 % of the half range) or
/// the axis slow (3 s at its slowest feed); the centre 0 where the stroke fits about it, else
/// the middle of the range. Machine coordinates (no work offset, no tool length), G94, mm and
/// deg. Fails for a machine without axes or cycles < 1.
struct ExcitationOptions {
  int cycles = 1;
  double cycle_s = 0;        ///< one cycle's motion time, for the header comment (0: not said)
  std::string tool_version;  ///< for the header comment
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};
Expected<std::string> excitation(const kin::Machine& machine, const ExcitationOptions& options);

/// Decimals of the emitted words: 1e-7 mm and 1e-8 deg keep the rounding of the program below
/// 1e-6 mm at the tool tip and 1e-9 rad in the tool axis (two rotary words at 1e-7 deg could
/// add up to 1.2e-9 rad), so that the test piece adds no error of its own to the study.
inline constexpr int kLinearDecimals = 7;
inline constexpr int kRotaryDecimals = 8;

}  // namespace ndcomp::testpiece
