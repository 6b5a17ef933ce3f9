#include "ndcomp/predictor/simulate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "ndcomp/core/options.hpp"
#include "ndcomp/predictor/drive_figures.hpp"
#include "ndcomp/predictor/servo.hpp"

namespace ndcomp::pred {

Expected<SimulationSummary> simulate(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                                     const std::function<void(const kin::TraceSample&)>& sink,
                                     const SimulateOptions& options) {
  require_valid(options, "SimulateOptions");
  // The path is built and planned as the interpolator reads it, once per pass of the feed
  // repairs and once more for the samples: a long program's path is never held whole.
  PathBuilder source(program, tp, m);
  const std::size_t moves = tp.moves.size();
  std::size_t passes = 1;  // of the repairs, seen so far; the samples' pass follows
  auto report = [&](std::size_t pass, std::size_t move) {
    if (options.progress) options.progress(pass * moves + move, (passes + 1) * moves);
  };
  auto plan = repaired_plan(source, m, {}, [&](int pass, std::uint32_t move) {
    passes = std::max(passes, static_cast<std::size_t>(pass) + 1);
    report(pass, move);
  });
  if (!plan) return plan.failure();
  const JointVector start = source.start();
  std::array<std::optional<AxisServo>, kin::kAxisCount> drives;
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (!m.has_axis[k]) continue;
    auto p = drive_parameters(m, k);
    if (!p) return p.failure();
    if (!*p) continue;
    if (auto runs = check_drive_settles(m, k, **p); !runs) return runs.failure();
    drives[k].emplace(**p, m.interpolator, start[k], kin::is_rotary(k));
  }
  SimulationSummary summary;
  summary.feed_repairs = plan->repairs();
  kin::TraceSample s;
  double tool_mm = m.tool_length_mm;  // of the segment the command is in
  auto step = [&](const JointVector& command, std::uint32_t line, bool rapid, std::size_t index) {
    s.t = static_cast<double>(index) * m.interpolator.period_s;
    s.line = line;
    s.rapid = rapid;
    s.command = command;
    for (int k = 0; k < kin::kAxisCount; ++k) {
      s.actual[k] = drives[k] ? drives[k]->follow(command[k]) : command[k];
    }
    s.command_pose = kin::forward(m, s.command, tool_mm);
    s.actual_pose = kin::forward(m, s.actual, tool_mm);
    summary.max_following_error = summary.max_following_error.cwiseMax((s.command - s.actual).cwiseAbs());
    sink(s);
    summary.samples = index + 1;
  };
  auto in_position = [&] {
    for (int k = 0; k < kin::kAxisCount; ++k) {
      const double band = kin::is_rotary(k) ? m.interpolator.in_position_rad : m.interpolator.in_position_mm;
      if (std::fabs(s.actual[k] - s.command[k]) > band) return false;
    }
    return true;
  };
  // Every predicted position is a number, or the prediction is refused where it stops being one.
  auto diverged = [&]() -> Error {
    int axis = 0;
    while (axis + 1 < kin::kAxisCount && std::isfinite(s.actual[axis])) ++axis;
    return Error::at(program.file, {s.line, 0},
                     fmt::format("the predicted motion of axis {} is not a number from t = {:.3f} s on: the "
                                 "drive model diverges; check axes.{}.servo ('ndcomp machine check {}')",
                                 kin::kAxisLetters[axis], s.t, kin::kAxisLetters[axis], m.file));
  };
  const auto settle = static_cast<std::size_t>(options.max_settle_s / m.interpolator.period_s);
  Interpolator ip(m, *plan);
  CommandSample c;
  std::uint32_t line = 0;
  bool rapid = false;
  std::size_t held = 0, waited = 0;  // periods held in all, and of the present wait
  while (ip.next(c, summary.samples == 0 || waited >= settle || in_position())) {
    waited = ip.held() > held ? waited + 1 : 0;
    held = ip.held();
    const Segment* g = ip.segment(c.segment);
    if (g) {
      line = g->line;
      rapid = g->rapid;
      tool_mm = g->tool_mm;
    }
    step(c.q, line, rapid, c.index);
    if (!s.actual.allFinite()) return diverged();
    if (g && c.index % 4096 == 0) report(passes, g->move);
  }
  if (ip.error()) return *ip.error();
  // The drives still lag the last command: hold it until they settle.
  const JointVector last = s.command;
  for (std::size_t i = 0; i < settle && !in_position(); ++i) {
    step(last, line, rapid, summary.samples);
    if (!s.actual.allFinite()) return diverged();
  }
  summary.duration_s = static_cast<double>(summary.samples - 1) * m.interpolator.period_s;
  return summary;
}

std::optional<std::string> SimulateOptions::invalid() const {
  if (!(max_settle_s >= 0)) return out_of_range("max_settle_s", max_settle_s, ">= 0");
  return std::nullopt;
}

}  // namespace ndcomp::pred
