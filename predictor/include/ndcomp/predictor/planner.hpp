#pragma once
/// The controller's look-ahead feed planning, streamed: the junction speeds by a backward pass
/// and the S-curve profile of every segment by a forward pass, reading only as far ahead as
/// the backward pass needs. The planned segments come out in path order with their start time
/// on the raw (unfiltered) time line.

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/kinematics/machine.hpp"
#include "ndcomp/predictor/path.hpp"
#include "ndcomp/predictor/scurve.hpp"

namespace ndcomp::pred {

/// The interpolation period and the two moving averages after interpolation.
struct PlanTiming {
  double period_s = 0.001;
  int filter1 = 1, filter2 = 1;  ///< moving-average lengths [periods]
};
PlanTiming plan_timing(const kin::Machine& m);

/// One segment with its feed profile.
struct PlannedSegment {
  Segment segment;
  SCurve profile;         ///< unused for a dwell
  double start_time = 0;  ///< [s], raw time line
  /// The largest speed the segment's end junction allows by its geometry (the turn and the
  /// curvature step of every axis) and the feed repairs [mm/s or rad/s]; 0 at a stop.
  double junction_cap = 0;
};

/// Planned segments in path order.
class PlanStream {
 public:
  virtual ~PlanStream() = default;
  /// The next planned segment; false after the last.
  virtual Expected<bool> next(PlannedSegment& out) = 0;
  /// When the raw command reaches the last end point: valid once next() has returned false.
  [[nodiscard]] virtual double end_time() const = 0;
  [[nodiscard]] virtual const PlanTiming& timing() const = 0;
  [[nodiscard]] virtual const JointVector& start() const = 0;  ///< axes before the first segment
};

/// Each factor of 0.85 by which the feed repairs lowered a segment's limits to keep the sampled
/// command within the axis limits, counted per segment (index in path order).
inline constexpr double kRepairFactor = 0.85;
struct FeedCuts {
  std::vector<std::uint8_t> count;  ///< per segment; segments past its end have none
  int passes = 0;                   ///< passes of the repair that lowered a feed
};

struct PlannerOptions {
  /// The most segments read ahead. The junction speed at a segment's end is the one the whole
  /// rest of the path allows once the backward pass from the segments read meets a limit of
  /// its own (a stop, a junction's cap, a feed) whatever lies beyond; where it does not within
  /// this many, the planner assumes a stop after them, as a controller whose look-ahead buffer
  /// ends there would.
  std::size_t max_ahead = std::size_t{1} << 16;  ///< raised to the machine's look-ahead + 2 at least
  std::size_t first_ahead = 64;                  ///< read ahead at first (doubled while not enough)
  /// The longest motion a program may last [s]: a day of machining, far above any program's;
  /// beyond it the prediction is refused at the block that passes it (F0.00001, G4 P1e9).
  double longest_motion_s = 24 * 3600.0;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// Plans the segments of `source` (read from where it stands) with the limits lowered by `cuts`.
class FeedPlanner final : public PlanStream {
 public:
  FeedPlanner(SegmentSource& source, const kin::Machine& m, FeedCuts cuts, const PlannerOptions& options = {});
  Expected<bool> next(PlannedSegment& out) override;
  [[nodiscard]] double end_time() const override { return clock_; }
  [[nodiscard]] const PlanTiming& timing() const override { return timing_; }
  [[nodiscard]] const JointVector& start() const override { return source_.start(); }
  [[nodiscard]] int repairs() const { return cuts_.passes; }  ///< passes of the repair that cut

 private:
  struct Ahead {
    Segment segment;
    MotionLimits limits;  ///< the segment's, lowered by its cuts
    double scale = 1;     ///< the cuts' factor
    double junction_cap = 0;
    double cap = 0;  ///< the end speed's bound by this junction alone (0: it stops)
    double end_speed = 0;
    bool end_speed_known = false;
  };
  Expected<void> read_ahead(std::size_t count);
  void bound_junctions();
  Expected<void> settle_end_speeds();
  SegmentSource& source_;
  const kin::Machine& machine_;
  FeedCuts cuts_;
  PlannerOptions options_;
  PlanTiming timing_;
  std::deque<Ahead> ahead_;
  std::size_t first_ = 0;    ///< path index of ahead_.front()
  std::size_t bounded_ = 0;  ///< entries of ahead_ whose cap is known, from the front
  std::size_t want_ = 0;     ///< entries to read ahead
  bool source_done_ = false;
  double v0_ = 0, clock_ = 0;  ///< speed at the present junction; raw time there
};

}  // namespace ndcomp::pred
