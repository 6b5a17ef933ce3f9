// One program's prediction as the page shows it, and its worst places.
#include <fmt/format.h>

#include <algorithm>
#include <deque>

#include "ndcomp/compensator/measured.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/predictor/path.hpp"
#include "ndcomp/report/report.hpp"

namespace ndcomp::report {

namespace {

/// Run::along of a measurement.
std::vector<double> places_along(const est::IdealPath& ideal, const est::Estimate& e) {
  std::vector<double> run_start(ideal.runs() + 1, 0.0);
  for (std::uint32_t k = 0; k < ideal.runs(); ++k) run_start[k + 1] = run_start[k] + ideal.run_length(k);
  std::vector<double> out;
  out.reserve(e.samples.size());
  for (const est::SampleError& s : e.samples) {
    const est::PathPosition p = ideal.position(s.foot);
    out.push_back(run_start[p.run] + p.s);
  }
  return out;
}

}  // namespace

Expected<Run> predict(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                      const est::IdealPath& ideal) {
  Run r;
  auto measured = comp::measure(program, tp, m, ideal, [&](const kin::TraceSample& s) {
    r.t.push_back(s.t);
    r.line.push_back(s.line);
    r.following.push_back(s.command - s.actual);
  });
  if (!measured) return measured.failure();
  r.measured = std::move(*measured);
  r.along = places_along(ideal, r.measured.estimate);
  r.source = "predicted on " + m.name;
  r.worst = worst_places(r, kWorstPlaces);
  return r;
}

Expected<Run> from_trace(const kin::Trace& trace, const kin::Machine& m, const nc::Program& program,
                         const nc::Toolpath& tp, const est::IdealPath& ideal) {
  auto actual = kin::trace_poses(trace, m, false);
  if (!actual) return actual.failure();
  auto command = kin::trace_poses(trace, m, true);
  if (!command) return command.failure();
  auto path = pred::build_path(program, tp, m);
  if (!path) return path.failure();
  const std::vector<std::size_t> rows = comp::log_feed_rows(trace, m, *path, pred::programmed_path(m, *path),
                                                            command->tips, comp::LogCheck{}.path_tolerance_mm);
  bool axes = true;  // every axis of the machine in both sides' columns
  for (int k = 0; k < kin::kAxisCount; ++k) {
    const auto a = static_cast<std::size_t>(k);
    axes = axes && (!m.has_axis[k] || (!trace.command[a].empty() && !trace.actual[a].empty()));
  }
  Run r;
  est::ToolSamples samples = comp::samples_at(*command, *actual, rows);
  for (const std::size_t row : rows) {
    r.t.push_back(trace.t[row]);
    r.line.push_back(trace.block.empty() ? 0 : trace.block[row]);
    if (!axes) continue;
    kin::JointVector f = kin::JointVector::Zero();
    for (int k = 0; k < kin::kAxisCount; ++k) {
      const auto a = static_cast<std::size_t>(k);
      if (m.has_axis[k]) f[k] = trace.command[a][row] - trace.actual[a][row];
    }
    r.following.push_back(f);
  }
  if (samples.actual.size() < 2) {
    return Error::at(trace.file, {},
                     fmt::format("{} samples outside the rapid moves of {}, at least 2 needed", samples.actual.size(),
                                 program.file));
  }
  if (auto moves = est::require_motion(samples, trace.file); !moves) return moves.failure();
  r.measured = comp::measure_samples(ideal, std::move(samples), trace.t.back() - trace.t.front());
  r.along = places_along(ideal, r.measured.estimate);
  r.source = "measured: " + trace.file;
  r.worst = worst_places(r, kWorstPlaces);
  return r;
}

emit::ToolPoseOf tool_pose_of(const kin::Machine& machine) {
  return [&machine](const nc::Toolpath& tp, const nc::Move& m) {
    const nc::Frame& f = tp.frames[m.frame];
    const kin::ToolPose pose =
        kin::forward(machine, pred::axes_of(machine, f, m.end), pred::move_tool(machine, f).length_mm);
    const Eigen::Vector3d tip = m.tool_length == nc::ToolLength::kRtcp ? pred::rtcp_tip(f, m.end) : pose.tip;
    emit::ToolPoint p;
    for (int i = 0; i < 3; ++i) {
      p.tip[i] = tip[i];
      p.axis[i] = pose.axis[i];
    }
    return p;
  };
}

std::vector<Place> worst_places(const Run& run, std::size_t count) {
  const auto& s = run.measured.estimate.samples;
  const std::size_t n = s.size(), apart = std::max<std::size_t>(1, n / 20);
  // The peaks: samples as large as any within `apart` of them (a monotone queue of the window's
  // candidates for its maximum), so that the shoulders of a broad peak are not places of their own.
  std::vector<std::size_t> peaks;
  std::deque<std::size_t> window;
  for (std::size_t right = 0; right < n + apart - 1; ++right) {
    if (right < n) {
      while (!window.empty() && s[window.back()].nd <= s[right].nd) window.pop_back();
      window.push_back(right);
    }
    if (right + 1 < apart) continue;
    const std::size_t k = right + 1 - apart;  // the window is [k - apart + 1, k + apart - 1]
    while (window.front() + apart <= k) window.pop_front();
    if (s[window.front()].nd <= s[k].nd) peaks.push_back(k);
  }
  std::stable_sort(peaks.begin(), peaks.end(), [&](std::size_t a, std::size_t b) { return s[a].nd > s[b].nd; });
  std::vector<Place> out;
  for (std::size_t k : peaks) {  // a plateau's samples are peaks alike: one of it
    if (out.size() == count) break;
    const bool near = std::any_of(out.begin(), out.end(),
                                  [&](const Place& p) { return (k > p.sample ? k - p.sample : p.sample - k) < apart; });
    if (!near) out.push_back({k, s[k].nd, run.line[k]});
  }
  return out;
}

}  // namespace ndcomp::report
