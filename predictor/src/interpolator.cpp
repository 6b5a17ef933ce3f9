#include "ndcomp/predictor/interpolator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

namespace ndcomp::pred {
namespace {

constexpr int kMaxRepairs = 30;
constexpr double kRepairFactor = 0.85;

int periods(double seconds, double period) {
  return std::max(1, static_cast<int>(std::lround(seconds / period)));
}

MotionLimits scaled(const MotionLimits& l, double f) {
  return {l.velocity * f, l.acceleration * f, l.jerk * f};
}

/// The largest speed at the junction p -> n: the velocity step of each axis (its tangent turns)
/// and the step of its curvature acceleration, spread by the two moving averages of lengths
/// t1, t2, must stay within the junction share of the axis' acceleration and jerk.
double junction_cap(const Segment& p, const Segment& n, const kin::Machine& m, double t1,
                    double t2) {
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

/// Look-ahead: at the end of segment i the controller must be able to stop within the
/// blocks it has read; where no stop lies within them, that bounds the junction speed.
std::vector<double> lookahead_caps(const std::vector<Segment>& s,
                                   const std::vector<MotionLimits>& lim, int blocks) {
  std::vector<double> cap(s.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i + 1 < s.size(); ++i) {
    double length = 0;
    // Only the slowing down counts: the speed bound is the fastest segment's.
    MotionLimits l{0, std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    bool stops = false;
    for (std::size_t j = i + 1; j < s.size() && j <= i + static_cast<std::size_t>(blocks); ++j) {
      length += s[j].length;
      l = {std::max(l.velocity, lim[j].velocity), std::min(l.acceleration, lim[j].acceleration),
           std::min(l.jerk, lim[j].jerk)};
      if (s[j].stop_at_end) {
        stops = true;
        break;
      }
    }
    if (!stops) cap[i] = SCurve::max_end_speed(length, 0, {std::max(l.velocity, lim[i].velocity),
                                                           l.acceleration, l.jerk});
  }
  return cap;
}

/// Junction speeds by a backward and a forward pass, the profile of every segment, and the time
/// line: after a stop the next segment starts on a period boundary once the filters have
/// brought the command to rest (exact stop).
Expected<bool> profile(Plan& p, const kin::Machine& m, const std::vector<double>& scale) {
  const std::vector<Segment>& s = p.path.segments;
  const std::size_t n = s.size();
  const double t = p.period_s, t1 = p.filter1 * t, t2 = p.filter2 * t;
  std::vector<MotionLimits> lim(n);
  for (std::size_t i = 0; i < n; ++i) lim[i] = scaled(s[i].limits, scale[i]);
  const std::vector<double> la = lookahead_caps(s, lim, m.interpolator.lookahead_blocks);
  std::vector<double> ve(n, 0.0);
  p.junction_cap.assign(n, 0.0);
  for (std::size_t i = n - 1; i-- > 0;) {
    if (s[i].kind == Segment::Kind::kDwell || s[i + 1].kind == Segment::Kind::kDwell) continue;
    p.junction_cap[i] = junction_cap(s[i], s[i + 1], m, t1, t2) * std::min(scale[i], scale[i + 1]);
    double v = p.junction_cap[i];
    v = std::min({v, la[i], lim[i].velocity, lim[i + 1].velocity,
                  SCurve::max_end_speed(s[i + 1].length, ve[i + 1], lim[i + 1])});
    ve[i] = v;
  }
  p.profiles.assign(n, SCurve{});
  p.start_time.assign(n, 0.0);
  double v0 = 0, clock = 0;
  for (std::size_t i = 0; i < n; ++i) {
    p.start_time[i] = clock;
    double duration = s[i].length;  // a dwell
    if (s[i].kind != Segment::Kind::kDwell) {
      double v1 = std::min(ve[i], SCurve::max_end_speed(s[i].length, v0, lim[i]));
      auto c = SCurve::plan(s[i].length, v0, v1, lim[i]);
      for (int retry = 0; !c && retry < 3; ++retry) {  // round-off at the edge of feasibility
        v1 = v1 > v0 ? v1 * (1 - 1e-9) - 1e-12 : v1;
        c = SCurve::plan(s[i].length, v0, v1, lim[i]);
      }
      if (!c) {
        return Error{fmt::format("{}:{}: error: no feed profile fits this block (speed {} -> {} "
                                 "over {})", p.path.file, s[i].line, v0, v1, s[i].length)};
      }
      p.profiles[i] = *c;
      duration = c->duration();
      v0 = v1;
    }
    clock += duration;
    if (s[i].stop_at_end || v0 == 0) {
      v0 = 0;
      clock = std::ceil(clock / t - 1e-9) * t;
      if (i + 1 < n) clock += (p.filter1 + p.filter2 - 2) * t;
    }
  }
  p.end_time = clock;
  return true;
}

/// Walks the command samples with their finite differences: fn(k, axis, velocity,
/// acceleration, jerk, size of the positions) for every axis of every sample from the fourth on.
void scan(const kin::Machine& m, const Plan& plan,
          const std::function<void(std::size_t, int, double, double, double, double)>& fn) {
  Interpolator ip(m, plan);
  CommandSample c;
  JointVector q[4];
  std::size_t count = 0;
  const double t = plan.period_s;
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
      const double scale = std::max({std::fabs(q0[k]), std::fabs(q1[k]), std::fabs(q2[k]),
                                     std::fabs(q3[k]), 1.0});
      fn(c.index, k, v, a, j, scale);
    }
  }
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

}  // namespace

Expected<Plan> plan_feed(Path path, const kin::Machine& m) {
  Plan p;
  p.path = std::move(path);
  p.period_s = m.interpolator.period_s;
  p.filter1 = periods(m.interpolator.acceleration_filter_s, p.period_s);
  p.filter2 = periods(m.interpolator.jerk_filter_s, p.period_s);
  const std::size_t n = p.path.segments.size();
  if (n == 0) return p;
  std::vector<double> scale(n, 1.0);
  const int span = p.filter1 + p.filter2 + 2;  // raw periods behind one filtered difference
  for (p.repairs = 0;; ++p.repairs) {
    if (auto r = profile(p, m, scale); !r) return Error{r.error()};
    std::vector<char> slow(n, 0);
    bool any = false;
    scan(m, p, [&](std::size_t k, int axis, double v, double a, double j, double size) {
      const kin::AxisLimits& l = m.limits[axis];
      const double t = p.period_s;
      if (!exceeds(v, l.velocity, 1, size, t) && !exceeds(a, l.acceleration, 2, size, t) &&
          !exceeds(j, l.jerk, 3, size, t)) {
        return;
      }
      any = true;
      const double lo = (static_cast<double>(k) - span) * p.period_s;
      const double hi = static_cast<double>(k) * p.period_s;
      auto first = std::upper_bound(p.start_time.begin(), p.start_time.end(), lo);
      auto last = std::upper_bound(p.start_time.begin(), p.start_time.end(), hi);
      const std::size_t a0 = first == p.start_time.begin() ? 0 : first - p.start_time.begin() - 1;
      const std::size_t a1 = last - p.start_time.begin();
      for (std::size_t i = a0; i < a1; ++i) slow[i] = 1;
    });
    if (!any) return p;
    if (p.repairs == kMaxRepairs) {
      return Error{fmt::format("{}: error: the interpolator could not meet the axis limits: lower "
                               "the feed or raise the interpolator's filter times", p.path.file)};
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (slow[i]) scale[i] *= kRepairFactor;
    }
  }
}

Interpolator::Interpolator(const kin::Machine& m, const Plan& plan) : machine_(m), plan_(plan) {
  const JointVector start =
      plan.path.segments.empty() ? plan.path.start : plan.path.segments.front().q0;
  window1_.assign(plan.filter1, start);
  window2_.assign(plan.filter2, start);
  segments_.assign((plan.filter1 + plan.filter2 - 2) / 2 + 1, 0);
  last_ = static_cast<std::size_t>(std::llround(plan.end_time / plan.period_s)) +
          static_cast<std::size_t>(plan.filter1 + plan.filter2 - 2);
}

JointVector Interpolator::raw_at(std::size_t k, std::uint32_t& segment) {
  const auto& s = plan_.path.segments;
  if (s.empty()) return plan_.path.start;
  const double t = static_cast<double>(k) * plan_.period_s;
  while (segment_ + 1 < s.size() && t >= plan_.start_time[segment_ + 1] - 1e-12) ++segment_;
  segment = segment_;
  const Segment& g = s[segment_];
  const double local = t - plan_.start_time[segment_];
  if (g.kind == Segment::Kind::kDwell || local <= 0) return local <= 0 ? g.q0 : g.q1;
  const SCurve& c = plan_.profiles[segment_];
  if (local >= c.duration()) return g.q1;
  return axes_at(machine_, g, std::clamp(c.at(local).position, 0.0, g.length));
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
  const std::size_t k = k_ - held_;  // on the plan's time line
  if (k > last_) return false;
  std::uint32_t segment = segment_;
  const std::uint32_t before = segment_;
  out.path = raw_at(k, segment);
  const auto& s = plan_.path.segments;
  if (!in_position && segment != before && s[segment - 1].stop_at_end) {
    // The plan has let the filters come to rest on the stop's end point: wait there.
    segment_ = segment - 1;
    segment = segment_;
    out.path = s[segment].q1;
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
  return true;
}

CommandExtremes command_extremes(const kin::Machine& m, const Plan& plan) {
  CommandExtremes e;
  const double t = plan.period_s;
  scan(m, plan, [&](std::size_t, int k, double v, double a, double j, double scale) {
    // Less the round-off of the differences, which is no motion of the machine.
    auto net = [&](double x, int n) { return std::max(0.0, std::fabs(x) - difference_roundoff(n, scale, t)); };
    e.velocity[k] = std::max(e.velocity[k], net(v, 1));
    e.acceleration[k] = std::max(e.acceleration[k], net(a, 2));
    e.jerk[k] = std::max(e.jerk[k], net(j, 3));
  });
  return e;
}

}  // namespace ndcomp::pred
