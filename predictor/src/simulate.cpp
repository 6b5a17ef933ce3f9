#include "ndcomp/predictor/simulate.hpp"

#include <fmt/format.h>

#include <cmath>
#include <optional>

#include "ndcomp/predictor/servo.hpp"

namespace ndcomp::pred {

Expected<SimulationSummary> simulate(const nc::Program& program, const nc::Toolpath& tp,
                                     const kin::Machine& m,
                                     const std::function<void(const kin::TraceSample&)>& sink,
                                     const SimulateOptions& options) {
  auto path = build_path(program, tp, m);
  if (!path) return Error{path.error()};
  auto plan = plan_feed(std::move(*path), m);
  if (!plan) return Error{plan.error()};
  const JointVector start =
      plan->path.segments.empty() ? plan->path.start : plan->path.segments.front().q0;
  std::array<std::optional<AxisServo>, kin::kAxisCount> drives;
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (!m.has_axis[k]) continue;
    auto p = drive_parameters(m, k);
    if (!p) return Error{p.error()};
    if (*p) drives[k].emplace(**p, m.interpolator, start[k], kin::is_rotary(k));
  }
  SimulationSummary summary;
  summary.feed_repairs = plan->repairs;
  kin::TraceSample s;
  auto step = [&](const JointVector& command, std::uint32_t line, bool rapid, std::size_t index) {
    s.t = static_cast<double>(index) * m.interpolator.period_s;
    s.line = line;
    s.rapid = rapid;
    s.command = command;
    for (int k = 0; k < kin::kAxisCount; ++k) {
      s.actual[k] = drives[k] ? drives[k]->follow(command[k]) : command[k];
    }
    s.command_pose = kin::forward(m, s.command);
    s.actual_pose = kin::forward(m, s.actual);
    summary.max_following_error =
        summary.max_following_error.cwiseMax((s.command - s.actual).cwiseAbs());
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
  const auto settle = static_cast<std::size_t>(options.max_settle_s / m.interpolator.period_s);
  Interpolator ip(m, *plan);
  CommandSample c;
  std::uint32_t line = 0;
  bool rapid = false;
  std::size_t held = 0, waited = 0;  // periods held in all, and of the present wait
  while (ip.next(c, summary.samples == 0 || waited >= settle || in_position())) {
    waited = ip.held() > held ? waited + 1 : 0;
    held = ip.held();
    if (!plan->path.segments.empty()) {
      line = plan->path.segments[c.segment].line;
      rapid = plan->path.segments[c.segment].rapid;
    }
    step(c.q, line, rapid, c.index);
    if (options.progress && c.index % 4096 == 0) options.progress(c.segment, plan->path.segments.size());
  }
  // The drives still lag the last command: hold it until they settle.
  const JointVector last = s.command;
  for (std::size_t i = 0; i < settle && !in_position(); ++i) step(last, line, rapid, summary.samples);
  summary.duration_s = static_cast<double>(summary.samples - 1) * m.interpolator.period_s;
  return summary;
}

}  // namespace ndcomp::pred
