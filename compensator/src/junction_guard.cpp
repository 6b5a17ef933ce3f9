#include "junction_guard.hpp"

#include <cmath>
#include <limits>

#include "ndcomp/predictor/interpolator.hpp"

namespace ndcomp::comp {

Expected<JunctionGuard> JunctionGuard::make(const nc::Program& program, const kin::Machine& m, const pred::Path& path,
                                            const NodePlacement& placement, const CompensateOptions& options) {
  auto plan = pred::plan_feed(path, m);
  if (!plan) return plan.failure();
  return JunctionGuard(program, m, path, placement, options, std::move(plan->profiles));
}

double JunctionGuard::original_speed(const Node& n) const {
  const std::size_t i = placement_.segment_of(n.move);
  const pred::SCurve& c = original_[i];
  return n.fraction >= 1 ? c.at(c.duration()).velocity : c.speed_at_position(n.fraction * path_.segments[i].length);
}

std::vector<std::size_t> JunctionGuard::slowed(const std::vector<Node>& nodes, const CorrectedProgram& corrected,
                                               std::optional<pred::FeedCuts>& cuts) const {
  std::vector<std::size_t> out, moves;
  auto tp = corrected.toolpath(nodes, moves);
  if (!tp) return out;  // out of reach: the next prediction says where
  // The junction cap at each move's end, planned as the interpolator reads the path (NaN: a
  // move without a segment, or the last one's).
  pred::PathBuilder source(program_, *tp, m_);
  if (!cuts) {
    auto found = pred::feed_cuts(source, m_);
    if (!found) return out;
    cuts = std::move(*found);
    source.rewind();
  }
  pred::FeedPlanner planner(source, m_, *cuts);
  std::vector<double> cap(tp->moves.size(), std::numeric_limits<double>::quiet_NaN());
  pred::PlannedSegment planned;
  std::size_t last = cap.size();
  for (;;) {
    auto more = planner.next(planned);
    if (!more) return out;
    if (!*more) break;
    last = planned.segment.move;
    cap[last] = planned.junction_cap;
  }
  if (last < cap.size()) cap[last] = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (nodes[k].pinned || std::isnan(cap[moves[k]])) continue;
    if (cap[moves[k]] < options_.junction_speed_share * original_speed(nodes[k])) out.push_back(k);
  }
  return out;
}

void JunctionGuard::relax_slowed_junctions(std::vector<Node>& nodes, const CorrectedProgram& corrected) const {
  std::optional<pred::FeedCuts> cuts;
  for (int round = 0; round < options_.max_junction_rounds; ++round) {
    const std::vector<std::size_t> slow = slowed(nodes, corrected, cuts);
    if (slow.empty()) break;
    const std::vector<Node> before = nodes;
    for (const std::size_t k : slow) {
      if (k == 0 || k + 1 >= nodes.size()) continue;
      const Node &a = before[k - 1], &b = before[k + 1];
      Node& n = nodes[k];
      if (a.place.run != n.place.run || b.place.run != n.place.run || b.place.s <= a.place.s) continue;
      const double w = (n.place.s - a.place.s) / (b.place.s - a.place.s);
      n.correction = 0.5 * (n.correction + a.correction + w * (b.correction - a.correction));
      n.turn = 0.5 * (n.turn + a.turn + w * (b.turn - a.turn));
      corrected.bound(n);
    }
  }
}

}  // namespace ndcomp::comp
