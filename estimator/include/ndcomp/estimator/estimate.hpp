#pragma once
/// Per-sample errors of an actual tool path against the ideal one (PAPER.md): the ND error
/// under the minimum-zone transform M(tau), the orientation error, the classical contouring
/// error, and two classical estimators from the literature that see only the command points
/// (tangent and three-point-arc approximation).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/estimator/ideal_path.hpp"
#include "ndcomp/estimator/zone.hpp"
#include "ndcomp/kinematics/trace.hpp"

namespace ndcomp::est {

/// Tool tips and axes per sample, workpiece frame [mm].
struct ToolSamples {
  std::vector<Vec3> command;      ///< command tool tip (for the classical estimators)
  std::vector<Vec3> actual;       ///< actual tool tip P_a
  std::vector<Vec3> actual_axis;  ///< actual tool axis O_a (unit)

  void add(const kin::TraceSample& s) {
    command.push_back(s.command_pose.tip);
    actual.push_back(s.actual_pose.tip);
    actual_axis.push_back(s.actual_pose.axis);
  }
};

/// A trace whose tool tip stays within this of its first sample did not move [mm].
inline constexpr double kStillMm = 1e-3;

/// Refuses samples with no path to measure: the command or the actual tool tip stays within
/// kStillMm of its first sample (a machine that stood still while it logged).
Expected<void> require_motion(const ToolSamples& s, const std::string& file);

struct EstimateOptions {
  ZoneOptions zone;
  bool final_only = false;  ///< one M, that of the whole path, for every sample (`--final`)
  /// Called every 256 samples with the samples registered so far and the total.
  std::function<void(std::size_t, std::size_t)> progress;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

struct SampleError {
  Vec3 e = Vec3::Zero();          ///< P_n - P_a, P_n the point of M C nearest P_a [mm]
  double nd = 0;                  ///< |e| [mm]
  double orientation_rad = 0;     ///< angle between O_a and R O(s_n)
  double classic = 0;             ///< distance from P_a to the untransformed ideal path [mm]
  Vec3 classic_e = Vec3::Zero();  ///< from P_a to its nearest point on the untransformed path
  Foot foot;                      ///< where M^-1 P_n lies on the ideal path
  double tangent_estimate = 0;    ///< classical estimator, tangent at the command point [mm]
  double arc_estimate = 0;        ///< classical estimator, arc through three command points [mm]
  /// Zone half-width over samples 0..tau (the whole path's with final_only): the least of the
  /// zones the placements of samples tau and later give over their own samples so far (each of
  /// which holds samples 0..tau), so xi never falls with tau; m is that placement.
  double xi = 0;
  RigidTransform m;
};

struct Estimate {
  std::vector<SampleError> samples;
  double xi = 0;                     ///< of the whole path: the form error is 2 xi
  RigidTransform m;                  ///< the whole path's M
  std::size_t resolves = 0;          ///< minimax solutions run
  std::size_t uncertified = 0;       ///< of them, those whose optimality could not be certified
  std::vector<std::size_t> support;  ///< samples on the final zone's boundary
};

/// The errors of every sample. `s.command` may be empty (then the classical estimators are 0).
Estimate estimate(const IdealPath& ideal, const ToolSamples& s, const EstimateOptions& options = {});

/// Classical estimators of the contouring error of `actual` from the command point `command`
/// and command points `before` and `after` it: the error vector without its part along the
/// tangent (before -> after), and the distance to the circle through the three points (the
/// tangent estimate where they are in line).
double tangent_estimate(const Vec3& before, const Vec3& command, const Vec3& after, const Vec3& actual);
double arc_estimate(const Vec3& before, const Vec3& command, const Vec3& after, const Vec3& actual);

/// Where each actual tool tip should be with the ideal path placed by a fixed M: the vector `e`
/// from it to the nearest point of M C on the tool's own branch (the branch its command point
/// is on: at a crossing the tool, a tracking error off, may lie nearer the other pass), and that
/// point's foot on C.
struct Deviation {
  Vec3 e = Vec3::Zero();
  Foot foot;
};
std::vector<Deviation> deviations(const IdealPath& ideal, const ToolSamples& s, const RigidTransform& m);

/// MAX and RMS of each error over the samples.
struct ErrorStats {
  struct Extremes {
    double max = 0, rms = 0;
  };
  Extremes nd, classic, orientation_rad, tangent, arc;
};
ErrorStats error_stats(const std::vector<SampleError>& samples);

/// ErrorStats gathered one sample at a time, in the samples' order.
class ErrorTally {
 public:
  void add(const SampleError& r);
  [[nodiscard]] ErrorStats stats() const;

 private:
  ErrorStats sums_;  ///< the maxima, and the sums of squares in place of the RMS
  std::size_t count_ = 0;
};

/// What estimate() with final_only gives of the whole path, without holding every sample's
/// errors (each taken and let go in turn): for a prediction judged by its figures alone.
struct FinalFigures {
  ErrorStats stats;   ///< error_stats of estimate()'s samples
  Estimate estimate;  ///< estimate()'s, without its samples
};
FinalFigures final_figures(const IdealPath& ideal, const ToolSamples& s, const ZoneOptions& zone = {});

/// Errors CSV (DESIGN.md), with the classical estimators as two extra columns at the end.
std::string errors_csv_header();
void append_errors_row(std::string& out, double t, std::uint32_t block, const SampleError& e);

}  // namespace ndcomp::est
