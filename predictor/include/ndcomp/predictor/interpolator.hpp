#pragma once
/// The controller's interpolator: look-ahead feed planning with S-curve profiles along the
/// segments of a Path, axis commands every interpolation period, then acceleration/deceleration
/// after interpolation (two moving averages). The command never exceeds an axis' velocity,
/// acceleration or jerk limit as seen by finite differences over the period: the planner's
/// bounds are checked on the sampled command and the feed lowered where one is not met.

#include <cstdint>
#include <deque>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/predictor/path.hpp"
#include "ndcomp/predictor/scurve.hpp"

namespace ndcomp::pred {

/// The feed profile of every segment.
struct Plan {
  Path path;
  std::vector<SCurve> profiles;    ///< per segment (unused for dwells)
  std::vector<double> start_time;  ///< per segment [s], on the raw (unfiltered) time line
  /// Per segment, the largest speed its end junction allows by its geometry (the turn and the
  /// curvature step of every axis) and the feed repairs [mm/s or rad/s]; 0 at a stop.
  std::vector<double> junction_cap;
  double end_time = 0;             ///< when the raw command reaches the last end point
  int filter1 = 1, filter2 = 1;    ///< moving-average lengths [periods]
  double period_s = 0.001;
  int repairs = 0;                 ///< passes that lowered the feed to meet a limit
};

/// Plans the feed over the path. Fails only when the limits cannot be met.
Expected<Plan> plan_feed(Path path, const kin::Machine& m);

struct CommandSample {
  std::size_t index = 0;    ///< period number; t = index * period
  JointVector q = JointVector::Zero();     ///< the command to the drives (filtered)
  JointVector path = JointVector::Zero();  ///< the interpolated point on the programmed path
                                           ///< (before the filters), at the same period
  std::uint32_t segment = 0;       ///< the segment of `q` (the filters' delay taken off)
  std::uint32_t path_segment = 0;  ///< the segment of `path`
};

/// Streams the command samples of a plan, from the start position at t = 0 until the filtered
/// command has come to rest on the last end point.
class Interpolator {
 public:
  Interpolator(const kin::Machine& m, const Plan& plan);
  /// The next sample; false when the motion is over. `in_position`: whether the drives have
  /// reached the last command (within the machine's in-position band). At an exact stop the
  /// command rests on the end point until they have, as a controller's in-position check
  /// holds the next block.
  bool next(CommandSample& out, bool in_position = true);
  [[nodiscard]] std::size_t held() const { return held_; }  ///< periods spent waiting so far

 private:
  JointVector raw_at(std::size_t k, std::uint32_t& segment);
  const kin::Machine& machine_;
  const Plan& plan_;
  std::size_t k_ = 0, last_ = 0, held_ = 0;
  std::uint32_t segment_ = 0;
  std::deque<JointVector> window1_, window2_;
  std::deque<std::uint32_t> segments_;
};

/// The largest |first, second, third difference| / period^n of each axis over the samples of
/// a plan: what the limit check measures.
struct CommandExtremes {
  JointVector velocity = JointVector::Zero(), acceleration = JointVector::Zero(),
              jerk = JointVector::Zero();
};
CommandExtremes command_extremes(const kin::Machine& m, const Plan& plan);

}  // namespace ndcomp::pred
