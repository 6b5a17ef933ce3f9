#include "ndcomp/predictor/interpolator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

namespace ndcomp::pred {
namespace {

constexpr int kMaxRepairs = 30;

/// Walks the command samples with their finite differences: fn(sample, axis, velocity,
/// acceleration, jerk, size of the positions) for every axis of every sample from the fourth on.
std::optional<Error> scan(const kin::Machine& m, Interpolator& ip,
                          const std::function<void(const CommandSample&, int, double, double, double, double)>& fn) {
  CommandSample c;
  JointVector q[4];
  std::size_t count = 0;
  const double t = ip.timing().period_s;
  while (ip.next(c)) {
    q[count % 4] = c.q;
    if (++count < 4) continue;
    const JointVector& q0 = q[(count - 1) % 4];
    const JointVector& q1 = q[(count - 2) % 4];
    const JointVector& q2 = q[(count - 3) % 4];
    const JointVector& q3 = q[(count - 4) % 4];
    for (int k = 0; k < kin::kAxisCount; ++k) {
      if (!m.has_axis[k]) continue;
      const double v = (q0[k] - q1[k]) / t;
      const double a = (q0[k] - 2 * q1[k] + q2[k]) / (t * t);
      const double j = (q0[k] - 3 * q1[k] + 3 * q2[k] - q3[k]) / (t * t * t);
      const double scale = std::max({std::fabs(q0[k]), std::fabs(q1[k]), std::fabs(q2[k]), std::fabs(q3[k]), 1.0});
      fn(c, k, v, a, j, scale);
    }
  }
  return ip.error();
}

/// Round-off of an n-th difference of positions of size `scale` over n periods t (a product,
/// not std::pow: this runs for every axis at every period).
double difference_roundoff(int n, double scale, double t) {
  double tn = t;
  for (int i = 1; i < n; ++i) tn *= t;
  return 4 * std::numeric_limits<double>::epsilon() * std::ldexp(scale, n) / tn;
}

/// Over the limit by more than the round-off of the difference.
bool exceeds(double value, double limit, int n, double scale, double t) {
  return std::fabs(value) > limit * (1 + 1e-9) + difference_roundoff(n, scale, t);
}

/// The planned segments of a plan held whole.
class PlanReplay final : public PlanStream {
 public:
  explicit PlanReplay(const Plan& plan) : plan_(plan) {}
  Expected<bool> next(PlannedSegment& out) override {
    if (next_ >= plan_.path.segments.size()) return false;
    out = {plan_.path.segments[next_], plan_.profiles[next_], plan_.start_time[next_], plan_.junction_cap[next_]};
    ++next_;
    return true;
  }
  [[nodiscard]] double end_time() const override { return plan_.end_time; }
  [[nodiscard]] const PlanTiming& timing() const override { return plan_.timing; }
  [[nodiscard]] const JointVector& start() const override { return plan_.path.start; }

 private:
  const Plan& plan_;
  std::size_t next_ = 0;
};

}  // namespace

Expected<FeedCuts> feed_cuts(SegmentSource& source, const kin::Machine& m,
                             const std::function<void(int, std::uint32_t)>& progress) {
  FeedCuts cuts;
  const PlanTiming timing = plan_timing(m);
  const int span = timing.filter1 + timing.filter2 + 2;  // raw periods behind one filtered difference
  for (cuts.passes = 0;; ++cuts.passes) {
    source.rewind();
    FeedPlanner planner(source, m, cuts);
    Interpolator ip(m, planner);
    std::vector<std::uint32_t> slow;  // ascending
    std::size_t marked = 0;           // segments before this one are in `slow`
    std::size_t reported = 1;         // the sample progress was last reported at
    const double t = timing.period_s;
    auto failed = scan(m, ip, [&](const CommandSample& c, int axis, double v, double a, double j, double size) {
      const std::size_t k = c.index;
      const Segment* g = ip.segment(c.path_segment);
      if (progress && g && k % 4096 == 0 && k != reported) {
        reported = k;
        progress(cuts.passes, g->move);
      }
      const kin::AxisLimits& l = m.limits[axis];
      if (!exceeds(v, l.velocity, 1, size, t) && !exceeds(a, l.acceleration, 2, size, t) &&
          !exceeds(j, l.jerk, 3, size, t)) {
        return;
      }
      const auto [first, last] = ip.segments_between((static_cast<double>(k) - span) * t, static_cast<double>(k) * t);
      for (std::size_t i = std::max(first, marked); i < last; ++i) slow.push_back(static_cast<std::uint32_t>(i));
      marked = std::max(marked, last);
    });
    if (failed) return *failed;
    if (slow.empty()) return cuts;
    if (cuts.passes == kMaxRepairs) {
      return Error::at(source.file(), {},
                       "the interpolator could not meet the axis limits: lower "
                       "the feed or raise the interpolator's filter times");
    }
    if (cuts.count.size() <= slow.back()) cuts.count.resize(slow.back() + 1, 0);
    for (const std::uint32_t i : slow) ++cuts.count[i];
  }
}

Expected<FeedPlanner> repaired_plan(SegmentSource& source, const kin::Machine& m, const PlannerOptions& options,
                                    const std::function<void(int, std::uint32_t)>& progress) {
  auto cuts = feed_cuts(source, m, progress);
  if (!cuts) return cuts.failure();
  source.rewind();
  return FeedPlanner(source, m, std::move(*cuts), options);
}

Expected<Plan> plan_feed(Path path, const kin::Machine& m) {
  Plan p;
  {
    PathSegments source(path);
    auto planner = repaired_plan(source, m);
    if (!planner) return planner.failure();
    p.timing = planner->timing();
    p.repairs = planner->repairs();
    p.profiles.reserve(path.segments.size());
    p.start_time.reserve(path.segments.size());
    p.junction_cap.reserve(path.segments.size());
    PlannedSegment s;
    for (;;) {
      auto more = planner->next(s);
      if (!more) return more.failure();
      if (!*more) break;
      p.profiles.push_back(s.profile);
      p.start_time.push_back(s.start_time);
      p.junction_cap.push_back(s.junction_cap);
    }
    p.end_time = planner->end_time();
  }
  p.path = std::move(path);
  return p;
}

Interpolator::Interpolator(const kin::Machine& m, PlanStream& plan) : plan_(plan), machine_(m), timing_(plan.timing()) {
  begin();
}

Interpolator::Interpolator(const kin::Machine& m, const Plan& plan)
    : replay_(std::make_unique<PlanReplay>(plan)), plan_(*replay_), machine_(m), timing_(plan.timing) {
  begin();
}

void Interpolator::begin() {
  const JointVector& start = plan_.start();
  window1_.assign(timing_.filter1, start);
  window2_.assign(timing_.filter2, start);
  segments_.assign((timing_.filter1 + timing_.filter2 - 2) / 2 + 1, 0);
  last_ = std::numeric_limits<std::size_t>::max();  // known once the plan is over
  read_next();
}

bool Interpolator::read_next() {
  if (plan_done_ || error_) return false;
  PlannedSegment s;
  auto more = plan_.next(s);
  if (!more) {
    error_ = more.failure();
    return false;
  }
  if (!*more) {
    plan_done_ = true;
    last_ = static_cast<std::size_t>(std::llround(plan_.end_time() / timing_.period_s)) +
            static_cast<std::size_t>(timing_.filter1 + timing_.filter2 - 2);
    return false;
  }
  live_.push_back(std::move(s));
  return true;
}

const Segment* Interpolator::segment(std::uint32_t index) const {
  return live_.empty() ? nullptr : &live_[index - first_].segment;
}

std::pair<std::size_t, std::size_t> Interpolator::segments_between(double t0, double t1) {
  while (!live_.empty() && live_.back().start_time <= t1 && read_next()) {
  }
  auto after = [&](double t) {
    return static_cast<std::size_t>(
        std::upper_bound(live_.begin(), live_.end(), t,
                         [](double x, const PlannedSegment& p) { return x < p.start_time; }) -
        live_.begin());
  };
  const std::size_t first = after(t0);
  return {first_ + (first == 0 ? 0 : first - 1), first_ + after(t1)};
}

JointVector Interpolator::raw_at(std::size_t k, std::uint32_t& segment) {
  if (live_.empty()) return plan_.start();
  const double t = static_cast<double>(k) * timing_.period_s;
  for (;;) {
    const std::size_t n = segment_ + 1 - first_;
    if (n >= live_.size() && !read_next()) break;
    if (t < live_[n].start_time - 1e-12) break;
    ++segment_;
  }
  segment = segment_;
  const PlannedSegment& p = live_[segment_ - first_];
  const Segment& g = p.segment;
  const double local = t - p.start_time;
  if (g.kind == Segment::Kind::kDwell || local <= 0) return local <= 0 ? g.q0 : g.q1;
  if (local >= p.profile.duration()) return g.q1;
  return axes_at(machine_, g, std::clamp(p.profile.at(local).position, 0.0, g.length));
}

namespace {
/// Mean of a window, as newest + mean of the differences: exact when the window is constant.
JointVector mean(const std::deque<JointVector>& w) {
  JointVector sum = JointVector::Zero();
  for (const JointVector& q : w) sum += q - w.back();
  return w.back() + sum / static_cast<double>(w.size());
}
}  // namespace

bool Interpolator::next(CommandSample& out, bool in_position) {
  if (error_) return false;
  const std::size_t k = k_ - held_;  // on the plan's time line
  if (k > last_) return false;
  std::uint32_t segment = segment_;
  const std::uint32_t before = segment_;
  out.path = raw_at(k, segment);
  if (error_) return false;
  if (!in_position && segment != before && live_[segment - 1 - first_].segment.stop_at_end) {
    // The plan has let the filters come to rest on the stop's end point: wait there.
    segment_ = segment - 1;
    segment = segment_;
    out.path = live_[segment - first_].segment.q1;
    ++held_;
  }
  window1_.pop_front();
  window1_.push_back(out.path);
  window2_.pop_front();
  window2_.push_back(mean(window1_));
  segments_.pop_front();
  segments_.push_back(segment);
  out.index = k_;
  out.q = mean(window2_);
  out.segment = segments_.front();
  out.path_segment = segment;
  ++k_;
  // Forget the segments behind both the filtered command and the last periods of the raw one
  // (the feed repairs look that far back).
  const std::size_t keep = std::min<std::size_t>(segments_.front(), segment_);
  const double since = (static_cast<double>(k) - (timing_.filter1 + timing_.filter2 + 4)) * timing_.period_s;
  while (first_ < keep && live_.size() > 1 && live_[1].start_time < since) {
    live_.pop_front();
    ++first_;
  }
  return true;
}

CommandExtremes command_extremes(const kin::Machine& m, Interpolator& ip) {
  CommandExtremes e;
  const double t = ip.timing().period_s;
  scan(m, ip, [&](const CommandSample&, int k, double v, double a, double j, double scale) {
    // Less the round-off of the differences, which is no motion of the machine.
    auto net = [&](double x, int n) { return std::max(0.0, std::fabs(x) - difference_roundoff(n, scale, t)); };
    e.velocity[k] = std::max(e.velocity[k], net(v, 1));
    e.acceleration[k] = std::max(e.acceleration[k], net(a, 2));
    e.jerk[k] = std::max(e.jerk[k], net(j, 3));
  });
  return e;
}

}  // namespace ndcomp::pred
