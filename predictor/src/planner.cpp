#include "ndcomp/predictor/planner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "ndcomp/core/options.hpp"

namespace ndcomp::pred {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

int periods(double seconds, double period) { return std::max(1, static_cast<int>(std::lround(seconds / period))); }

MotionLimits scaled(const MotionLimits& l, double f) { return {l.velocity * f, l.acceleration * f, l.jerk * f}; }

/// The largest speed at the junction p -> n: the velocity step of each axis (its tangent turns)
/// and the step of its curvature acceleration, spread by the two moving averages of lengths
/// t1, t2, must stay within the junction share of the axis' acceleration and jerk.
double junction_cap(const Segment& p, const Segment& n, const kin::Machine& m, double t1, double t2) {
  if (p.stop_at_end) return 0;
  const double share = 1 - kPathShare;
  double v = std::min(p.limits.velocity, n.limits.velocity);
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (!m.has_axis[k]) continue;
    const kin::AxisLimits& l = m.limits[k];
    const double step = std::fabs(n.tangent0[k] - p.tangent1[k]);
    if (step > 0) v = std::min(v, share * std::min(l.acceleration * t1, l.jerk * t1 * t2) / step);
    const double bend = std::fabs(n.curvature0[k] - p.curvature1[k]);
    if (bend > 0) v = std::min(v, std::sqrt(share * l.jerk * t1 / bend));
  }
  return v;
}

bool is_dwell(const Segment& g) { return g.kind == Segment::Kind::kDwell; }

}  // namespace

PlanTiming plan_timing(const kin::Machine& m) {
  PlanTiming t;
  t.period_s = m.interpolator.period_s;
  t.filter1 = periods(m.interpolator.acceleration_filter_s, t.period_s);
  t.filter2 = periods(m.interpolator.jerk_filter_s, t.period_s);
  return t;
}

FeedPlanner::FeedPlanner(SegmentSource& source, const kin::Machine& m, FeedCuts cuts, const PlannerOptions& options)
    : source_(source),
      machine_(m),
      cuts_(std::move(cuts)),
      options_(options),
      timing_(plan_timing(m)),
      want_(std::max<std::size_t>(2, options.first_ahead)) {
  require_valid(options, "PlannerOptions");
  // Room for one segment's look-ahead at least.
  const auto blocks = static_cast<std::size_t>(std::max(0, m.interpolator.lookahead_blocks));
  options_.max_ahead = std::max(options_.max_ahead, blocks + 2);
  want_ = std::min(want_, options_.max_ahead);
}

Expected<void> FeedPlanner::read_ahead(std::size_t count) {
  while (!source_done_ && ahead_.size() < count) {
    Ahead e;
    auto more = source_.next(e.segment);
    if (!more) return more.failure();
    if (!*more) {
      source_done_ = true;
      break;
    }
    const std::size_t i = first_ + ahead_.size();
    for (int c = 0; c < (i < cuts_.count.size() ? cuts_.count[i] : 0); ++c) e.scale *= kRepairFactor;
    e.limits = scaled(e.segment.limits, e.scale);
    ahead_.push_back(std::move(e));
  }
  return {};
}

/// The bound on each end speed that its junction sets alone: the junction's cap, both segments'
/// speed limits, and the look-ahead (within the blocks the controller has read, the motion must
/// be able to stop). Known once the segments it depends on have been read.
void FeedPlanner::bound_junctions() {
  const int blocks = machine_.interpolator.lookahead_blocks;
  const double t1 = timing_.filter1 * timing_.period_s, t2 = timing_.filter2 * timing_.period_s;
  for (; bounded_ < ahead_.size(); ++bounded_) {
    const std::size_t i = bounded_;
    Ahead& e = ahead_[i];
    if (i + 1 == ahead_.size()) {
      if (!source_done_) return;
      e.cap = 0;  // the end of the path
      continue;
    }
    const Ahead& n = ahead_[i + 1];
    if (is_dwell(e.segment) || is_dwell(n.segment)) {
      e.cap = e.junction_cap = 0;
      continue;
    }
    // Only the slowing down counts: the speed bound is the fastest segment's.
    double length = 0;
    MotionLimits l{0, kInf, kInf};
    bool stops = false;
    std::size_t j = i + 1;
    for (; j < ahead_.size() && j <= i + static_cast<std::size_t>(blocks); ++j) {
      const Ahead& a = ahead_[j];
      length += a.segment.length;
      l = {std::max(l.velocity, a.limits.velocity), std::min(l.acceleration, a.limits.acceleration),
           std::min(l.jerk, a.limits.jerk)};
      if (a.segment.stop_at_end) {
        stops = true;
        break;
      }
    }
    const bool beyond = !stops && j == ahead_.size() && j <= i + static_cast<std::size_t>(blocks);
    if (beyond && !source_done_) return;  // the look-ahead reaches past the segments read
    const double lookahead =
        stops ? kInf
              : SCurve::max_end_speed(length, 0, {std::max(l.velocity, e.limits.velocity), l.acceleration, l.jerk});
    e.junction_cap = junction_cap(e.segment, n.segment, machine_, t1, t2) * std::min(e.scale, n.scale);
    e.cap = std::min({e.junction_cap, lookahead, e.limits.velocity, n.limits.velocity});
  }
}

/// The backward pass: the end speed at a junction is its own bound or the speed from which the
/// next segment can slow down to the next end speed, whichever is less. Read ahead until the
/// pass from the last segment read, started from rest (the least the rest of the path can
/// allow), meets a junction's own bound with room to spare: from there back the speeds are
/// those of the whole path, whatever lies beyond.
Expected<void> FeedPlanner::settle_end_speeds() {
  auto slow_down = [&](std::size_t i, double end_speed) {  // from the end of segment i
    const Ahead& n = ahead_[i + 1];
    return SCurve::max_end_speed(n.segment.length, end_speed, n.limits);
  };
  auto settle_below = [&](std::size_t from, double end_speed) {
    ahead_[from].end_speed = end_speed;
    ahead_[from].end_speed_known = true;
    for (std::size_t i = from; i-- > 0;) {
      ahead_[i].end_speed = std::min(ahead_[i].cap, slow_down(i, ahead_[i + 1].end_speed));
      ahead_[i].end_speed_known = true;
    }
  };
  for (;;) {
    if (auto r = read_ahead(want_); !r) return r;
    bound_junctions();
    for (std::size_t i = 0; i < bounded_; ++i) {
      if (ahead_[i].cap == 0) {  // it stops whatever follows
        settle_below(i, 0);
        return {};
      }
    }
    if (bounded_ > 0) {
      const std::size_t last = bounded_ - 1;
      // The pass from rest leaves its lower bounds in end_speed, not yet known.
      for (std::size_t i = last + 1; i-- > 0;) {
        const double reach = slow_down(i, i == last ? 0.0 : ahead_[i + 1].end_speed);
        if (reach >= ahead_[i].cap * (1 + 1e-9)) {
          settle_below(i, ahead_[i].cap);
          // Read four times as far ahead as the pass needed: three quarters of its work is kept.
          want_ = std::clamp(4 * (last + 1 - i), want_, options_.max_ahead);
          return {};
        }
        ahead_[i].end_speed = std::min(ahead_[i].cap, reach);
      }
      if (ahead_.size() >= options_.max_ahead) {
        // A stop assumed after the last segment read: the first half is planned with it, the
        // rest waits for more of the path.
        for (std::size_t i = 0; i <= last / 2; ++i) ahead_[i].end_speed_known = true;
        return {};
      }
    }
    want_ = std::min(std::max<std::size_t>(2 * ahead_.size(), want_), options_.max_ahead);
  }
}

Expected<bool> FeedPlanner::next(PlannedSegment& out) {
  if (ahead_.empty()) {
    if (auto r = read_ahead(1); !r) return r.failure();
    if (ahead_.empty()) return false;
  }
  if (!ahead_.front().end_speed_known) {
    if (auto r = settle_end_speeds(); !r) return r.failure();
  }
  // The forward pass and the time line: after a stop the next segment starts on a period
  // boundary once the filters have brought the command to rest (exact stop).
  Ahead& e = ahead_.front();
  const Segment& g = e.segment;
  const double t = timing_.period_s;
  out.start_time = clock_;
  out.junction_cap = e.junction_cap;
  out.profile = SCurve{};
  double duration = g.length;  // a dwell
  if (!is_dwell(g)) {
    double v1 = std::min(e.end_speed, SCurve::max_end_speed(g.length, v0_, e.limits));
    auto c = SCurve::plan(g.length, v0_, v1, e.limits);
    for (int retry = 0; !c && retry < 3; ++retry) {  // round-off at the edge of feasibility
      v1 = v1 > v0_ ? v1 * (1 - 1e-9) - 1e-12 : v1;
      c = SCurve::plan(g.length, v0_, v1, e.limits);
    }
    if (!c) {
      return Error::at(source_.file(), {g.line, 0},
                       fmt::format("no feed profile fits this block (speed {} -> {} over {})", v0_, v1, g.length));
    }
    out.profile = *c;
    duration = c->duration();
    v0_ = v1;
  }
  clock_ += duration;
  if (clock_ > options_.longest_motion_s) {  // F0.00001 or G4 P1e9: a prediction of years
    return Error::at(source_.file(), {g.line, 0},
                     fmt::format("the program's motion lasts longer than {:g} h by this block ({:.4g} s "
                                 "of it); is its feed or dwell what was meant?",
                                 options_.longest_motion_s / 3600, duration));
  }
  const bool last = ahead_.size() == 1 && source_done_;
  if (g.stop_at_end || v0_ == 0) {
    v0_ = 0;
    clock_ = std::ceil(clock_ / t - 1e-9) * t;
    if (!last) clock_ += (timing_.filter1 + timing_.filter2 - 2) * t;
  }
  out.segment = std::move(e.segment);
  ahead_.pop_front();
  ++first_;
  if (bounded_ > 0) --bounded_;
  return true;
}

std::optional<std::string> PlannerOptions::invalid() const {
  if (first_ahead < 1) return out_of_range("first_ahead", static_cast<double>(first_ahead), ">= 1");
  if (!(longest_motion_s > 0)) return out_of_range("longest_motion_s", longest_motion_s, "> 0");
  return std::nullopt;
}

}  // namespace ndcomp::pred
