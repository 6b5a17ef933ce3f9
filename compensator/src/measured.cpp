#include "ndcomp/compensator/measured.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "ndcomp/compensator/compensate.hpp"
#include "ndcomp/core/options.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/predictor/path.hpp"

namespace ndcomp::comp {
namespace {

/// The median of `values` (reordered), the upper one of an even count; 0 of none.
double median_of(std::vector<double>& values) {
  if (values.empty()) return 0;
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

/// Rows evenly spaced at one of the machine's periods: that period, or why not.
Expected<double> log_period(const kin::Trace& log, const kin::Machine& m, double tolerance) {
  std::vector<double> steps;
  for (std::size_t r = 1; r < log.size(); ++r) steps.push_back(log.t[r] - log.t[r - 1]);
  std::vector<double> sorted = steps;
  const double period = median_of(sorted);
  for (std::size_t k = 0; k < steps.size(); ++k) {
    if (std::fabs(steps[k] - period) > tolerance * period) {
      return Error::at(log.file, {log.rows[k + 1], 0},
                       fmt::format("the log's rows are not evenly spaced: t {:.6g} -> {:.6g} s is {:.6g} s where "
                                   "the log's period is {:.6g} s",
                                   log.t[k], log.t[k + 1], steps[k], period));
    }
  }
  for (const double machine : {m.interpolator.period_s, m.interpolator.servo_period_s}) {
    if (std::fabs(period - machine) <= tolerance * machine) return period;
  }
  return Error::at(log.file, {log.rows.front(), 0},
                   fmt::format("the log's period {:.6g} s is neither machine {}'s interpolation period {:.6g} s "
                               "nor its servo period {:.6g} s",
                               period, m.name, m.interpolator.period_s, m.interpolator.servo_period_s));
}

/// The share of the path's runs that the places `at` (run, length along it) pass: the runs cut
/// in bins of `bin` mm, the share of bins with a place in them.
double coverage_of(const est::IdealPath& path, const std::vector<est::PathPosition>& at, double bin) {
  std::vector<std::vector<std::uint8_t>> seen(path.runs());
  double total = 0;
  for (std::uint32_t run = 0; run < path.runs(); ++run) {
    seen[run].assign(static_cast<std::size_t>(std::ceil(path.run_length(run) / bin)) + 1, 0);
    total += static_cast<double>(seen[run].size());
  }
  double passed = 0;
  for (const est::PathPosition& p : at) {
    std::uint8_t& b =
        seen[p.run][static_cast<std::size_t>(std::clamp(p.s / bin, 0.0, static_cast<double>(seen[p.run].size() - 1)))];
    passed += b == 0 ? 1 : 0;
    b = 1;
  }
  return total > 0 ? passed / total : 0;
}

/// A move of the program as the tool tip passes it: a polyline, and whether it is a rapid.
struct Leg {
  std::vector<est::Vec3> points;
  bool rapid = false;
  double length = 0;
};

/// The nearest point of a leg to p at `from` or later along it: its distance and place.
struct LegFoot {
  double distance = std::numeric_limits<double>::infinity();
  double u = 0;
};
LegFoot foot_on(const Leg& leg, const est::Vec3& p, double from) {
  LegFoot best;
  if (from <= 0) best = {(p - leg.points.front()).norm(), 0};
  double start = 0;
  for (std::size_t k = 1; k < leg.points.size(); ++k) {
    const est::Vec3 a = leg.points[k - 1], ab = leg.points[k] - a;
    const double length = ab.norm();
    if (length > 0 && start + length >= from) {
      const double least = std::max(0.0, (from - start) / length);
      const double w = std::clamp((p - a).dot(ab) / (length * length), least, 1.0);
      if (const double d = (p - a - w * ab).norm(); d < best.distance) best = {d, start + w * length};
    }
    start += length;
  }
  if (std::isinf(best.distance)) best = {(p - leg.points.back()).norm(), start};  // from its end on
  return best;
}

/// The program's moves in order, rapids included: feed moves as their programmed tool-tip
/// path, a rapid as the tool tip moves with its axes linear between its ends (a controller's
/// own rapid may differ: only feed rows are checked against the path).
std::vector<Leg> legs_of(const kin::Machine& m, const pred::Path& path, const pred::ProgrammedPath& programmed) {
  std::vector<Leg> legs;
  std::size_t previous_end = pred::ProgrammedPath::kNoPoint;
  for (std::size_t i = 0; i < path.segments.size(); ++i) {
    const pred::Segment& g = path.segments[i];
    if (g.kind == pred::Segment::Kind::kDwell || g.length <= 0) continue;
    Leg leg;
    leg.rapid = g.rapid;
    if (g.rapid || programmed.ends[i] == pred::ProgrammedPath::kNoPoint) {
      // The axes linear (G00): where rotary axes turn, the tip bows away from the chord.
      constexpr int kParts = 64;
      for (int k = 0; k <= kParts; ++k) {
        const double w = static_cast<double>(k) / kParts;
        leg.points.push_back(kin::forward(m, g.q0 + w * (g.q1 - g.q0), g.tool_mm).tip);
      }
      previous_end = pred::ProgrammedPath::kNoPoint;
    } else {
      // From the point the move starts at: the end of the feed move before, else its run's start.
      const std::size_t end = programmed.ends[i];
      const std::size_t start = previous_end != pred::ProgrammedPath::kNoPoint
                                    ? previous_end
                                    : *(std::upper_bound(programmed.breaks.begin(), programmed.breaks.end(), end) - 1);
      leg.points.assign(programmed.tips.begin() + static_cast<std::ptrdiff_t>(start),
                        programmed.tips.begin() + static_cast<std::ptrdiff_t>(end) + 1);
      previous_end = end;
    }
    for (std::size_t k = 1; k < leg.points.size(); ++k) leg.length += (leg.points[k] - leg.points[k - 1]).norm();
    legs.push_back(std::move(leg));
  }
  return legs;
}

/// A command that goes back along its move by more than this [mm] is on the next one: a
/// controller's set point does not run backwards.
constexpr double kBack = 1e-3;

/// Each row's move: the log's command walked along the program's moves in order, never back
/// along its own move by more than kBack (a move that retraces the one before: a plunge after a
/// rapid down), on to a later move where that is nearer; looked at as far as the
/// command can have got since the row before, and, where no move is within the tolerance, on to
/// the first one that is. The first row from the nearest of all. Returns the rows on feed moves.
std::vector<std::size_t> walked_feed_rows(const std::vector<Leg>& legs, const std::vector<est::Vec3>& command,
                                          double tolerance) {
  std::vector<std::size_t> out;
  std::size_t j = 0;
  LegFoot at;
  for (std::size_t k = 0; k < legs.size(); ++k) {
    if (const LegFoot f = foot_on(legs[k], command[0], 0); f.distance < at.distance) at = f, j = k;
  }
  double reached = at.u;  // the farthest place along the present move so far
  std::size_t previous = j;
  for (std::size_t r = 0; r < command.size(); ++r) {
    if (r > 0) {
      at = foot_on(legs[j], command[r], reached - kBack);
      const double reach = (command[r] - command[r - 1]).norm() + tolerance;
      double ahead = legs[j].length - at.u;
      const std::size_t from = j;
      for (std::size_t k = from + 1; k < legs.size(); ++k) {
        const bool near = ahead <= reach || k == from + 1;
        if (!near && at.distance <= tolerance) break;
        if (const LegFoot f = foot_on(legs[k], command[r], 0); f.distance < at.distance) {
          at = f;
          j = k;
          if (!near) break;  // lost, and found again: the first move within reach
        }
        ahead += legs[k].length;
      }
    }
    reached = j == previous ? std::max(reached, at.u) : at.u;
    previous = j;
    if (!legs[j].rapid) out.push_back(r);
  }
  return out;
}

}  // namespace

std::optional<std::string> LogCheck::invalid() const {
  if (!(path_tolerance_mm > 0)) return out_of_range("path_tolerance_mm", path_tolerance_mm, "> 0");
  if (!(min_coverage >= 0 && min_coverage <= 1)) return out_of_range("min_coverage", min_coverage, "in [0, 1]");
  if (!(period_tolerance >= 0 && period_tolerance < 1))
    return out_of_range("period_tolerance", period_tolerance, "in [0, 1)");
  if (!(max_lag_s > 0)) return out_of_range("max_lag_s", max_lag_s, "> 0");
  return std::nullopt;
}

double noise_of(const std::vector<est::Vec3>& positions) {
  std::vector<double> sizes;
  for (std::size_t i = 2; i < positions.size(); ++i) {
    const est::Vec3 d = positions[i] - 2 * positions[i - 1] + positions[i - 2];
    for (int k = 0; k < 3; ++k) sizes.push_back(std::fabs(d[k]));
  }
  return median_of(sizes) / (0.6744897501960817 * std::sqrt(6.0));
}

double lag_of(const std::vector<est::Vec3>& earlier, const std::vector<est::Vec3>& later, double period_s,
              double max_s) {
  const std::size_t n = std::min(earlier.size(), later.size());
  if (n < 3) return 0;
  // Where samples were left out between two (a rapid's), `earlier` jumps: no pair spans it.
  std::vector<double> steps;
  for (std::size_t i = 1; i < n; ++i) steps.push_back((earlier[i] - earlier[i - 1]).norm());
  std::vector<double> sorted = steps;
  const double jump = std::max(0.01, 10 * median_of(sorted));
  std::vector<std::size_t> stretch(n, 0);  // the stretch each sample is in
  for (std::size_t i = 1; i < n; ++i) stretch[i] = stretch[i - 1] + (steps[i - 1] > jump ? 1 : 0);
  const auto most = std::min<std::size_t>(static_cast<std::size_t>(max_s / period_s) + 1, n - 2);
  std::vector<double> mean(most + 1, 0.0);
  for (std::size_t k = 0; k <= most; ++k) {
    double sum = 0;
    std::size_t count = 0;
    for (std::size_t i = most; i < n; ++i) {  // the same samples for every shift, so that the means compare
      if (stretch[i - k] != stretch[i]) continue;
      sum += (later[i] - earlier[i - k]).squaredNorm();
      ++count;
    }
    mean[k] = count > 0 ? sum / static_cast<double>(count) : std::numeric_limits<double>::infinity();
  }
  const auto best = static_cast<std::size_t>(std::min_element(mean.begin(), mean.end()) - mean.begin());
  double shift = static_cast<double>(best);
  if (best > 0 && best < most) {
    const double a = mean[best - 1], b = mean[best], c = mean[best + 1];
    if (const double curvature = a - 2 * b + c; curvature > 0) shift += 0.5 * (a - c) / curvature;
  }
  return shift * period_s;
}

std::vector<std::size_t> log_feed_rows(const kin::Trace& log, const kin::Machine& m, const pred::Path& path,
                                       const pred::ProgrammedPath& programmed,
                                       const std::vector<est::Vec3>& command_tips, double tolerance_mm) {
  const bool marked = !log.rapid.empty() || !log.block.empty();  // the log says which block each row is of
  return marked ? kin::feed_rows(log, programmed.rapid_lines)
                : walked_feed_rows(legs_of(m, path, programmed), command_tips, tolerance_mm);
}

est::ToolSamples samples_at(const kin::TracePoses& command, const kin::TracePoses& actual,
                            const std::vector<std::size_t>& rows) {
  est::ToolSamples samples;
  samples.command.reserve(rows.size());
  samples.actual.reserve(rows.size());
  samples.actual_axis.reserve(rows.size());
  for (const std::size_t r : rows) {
    samples.command.push_back(command.tips[r]);
    samples.actual.push_back(actual.tips[r]);
    samples.actual_axis.push_back(actual.axes[r]);
  }
  return samples;
}

Expected<MeasuredRun> measured_run(const kin::Trace& log, const kin::Machine& m, const nc::Program& program,
                                   const nc::Toolpath& tp, const LogCheck& check) {
  require_valid(check, "LogCheck");
  MeasuredRun out;
  out.rows = log.size();
  if (log.size() < 2) return Error::at(log.file, {}, fmt::format("{} rows in the log, at least 2 needed", log.size()));
  auto period = log_period(log, m, check.period_tolerance);
  if (!period) return period.failure();
  out.period_s = *period;
  out.duration_s = log.t.back() - log.t.front();
  auto moves = pred::build_path(program, tp, m);
  if (!moves) return moves.failure();
  const pred::ProgrammedPath programmed = pred::programmed_path(m, *moves);
  if (programmed.tips.empty()) return pred::no_feed_moves(program.file);
  const est::IdealPath path = ideal_path(programmed);
  auto command = kin::trace_poses(log, m, true);
  if (!command) return command.failure();
  auto actual = kin::trace_poses(log, m, false);
  if (!actual) return actual.failure();

  out.feed_rows = log_feed_rows(log, m, *moves, programmed, command->tips, check.path_tolerance_mm);
  std::vector<est::PathPosition> places;
  double largest_step = 0;
  for (std::size_t k = 0; k < out.feed_rows.size(); ++k) {
    const std::size_t r = out.feed_rows[k];
    const est::Foot foot = path.foot(command->tips[r]);
    if (foot.distance > check.path_tolerance_mm) {
      return Error::at(log.file, {log.rows[r], 0},
                       fmt::format("at t {} s the log's command tool tip is {:.6f} mm from the path of {} (at "
                                   "most {} mm): a log of another program?",
                                   log.t[r], foot.distance, program.file, check.path_tolerance_mm));
    }
    out.command_offset_mm = std::max(out.command_offset_mm, foot.distance);
    if (k > 0 && out.feed_rows[k - 1] + 1 == r) {
      largest_step = std::max(largest_step, (command->tips[r] - command->tips[r - 1]).norm());
    }
    places.push_back(path.position(foot));
  }
  // Passed: bins no shorter than the command moves between two rows.
  out.coverage = coverage_of(path, places, std::max(0.5, 2 * largest_step));
  if (out.coverage < check.min_coverage) {
    return Error::at(log.file, {},
                     fmt::format("the log's command passes {:.1f} % of the feed path of {} (at least {:.1f} % "
                                 "within {} mm): a log of another program?",
                                 100 * out.coverage, program.file, 100 * check.min_coverage, check.path_tolerance_mm));
  }
  out.samples = samples_at(*command, *actual, out.feed_rows);
  if (auto motion = est::require_motion(out.samples, log.file); !motion) return motion.failure();
  out.noise_mm = noise_of(out.samples.actual);
  // Over the feed rows, as the model's prediction is measured (compensate_measured).
  out.lag_s = lag_of(out.samples.command, out.samples.actual, out.period_s, check.max_lag_s + out.period_s);
  if (out.lag_s > check.max_lag_s) {
    return Error::at(log.file, {},
                     fmt::format("the log's actual positions lag its command by more than {} s: its actual columns "
                                 "are shifted against the command",
                                 check.max_lag_s));
  }
  return out;
}

}  // namespace ndcomp::comp
