#include "corrected_program.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/predictor/interpolator.hpp"

namespace ndcomp::comp {

CorrectedProgram::CorrectedProgram(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                                   const CompensateOptions& options)
    : program_(program), tp_(tp), m_(m), options_(options), styles_(program, corrected_decimals(tp)) {}

Expected<kin::JointVector> CorrectedProgram::axes(const nc::Move& mv, const Node& n) const {
  kin::JointVector target = n.q;
  const bool turned = !n.turn.isZero();
  Vec3 axis = n.pose.axis;
  if (turned) {
    // The rotary axes by damped least squares on d(axis)/dq: near a singular pose (the tool
    // along a rotary axis) a small turn would otherwise swing that axis round (a 0.08 deg turn
    // of a vertical tool took C through tens of degrees); there the turn is only partly made.
    // Only the rotary axes the program names turn.
    Eigen::Matrix3d j = kin::jacobian(m_, n.q).block<3, 3>(3, 3);
    for (int a = kin::kA; a < kin::kAxisCount; ++a) {
      if (!programmed_axis(tp_, a)) j.col(a - kin::kA).setZero();
    }
    const Vec3 wanted = (n.pose.axis + n.turn).normalized() - n.pose.axis;
    const double damping = options_.turn_damping;
    target.tail<3>() +=
        j.transpose() * (j * j.transpose() + damping * damping * Eigen::Matrix3d::Identity()).ldlt().solve(wanted);
    axis = kin::forward(m_, target).axis;
  }
  if (turned || (mv.tool_length != nc::ToolLength::kRtcp && !n.correction.isZero())) {
    kin::InverseOptions io;
    io.check_limits = false;  // bound() keeps the axes within their limits
    io.tool_length_mm = n.tool_mm;
    const auto sol = kin::inverse(m_, {n.pose.tip + n.correction, axis}, target, io);
    if (!sol) return sol.failure();
    for (int a = 0; a < 3; ++a) {
      if (programmed_axis(tp_, a)) target[a] = sol->q[a];  // the rotary axes as programmed, or as turned above
    }
  }
  return target;
}

nc::AxisVector CorrectedProgram::move_end(const nc::Move& mv, const Node& n, const kin::JointVector& q) const {
  const nc::Frame& f = tp_.frames[mv.frame];
  nc::AxisVector work = pred::work_of(m_, f, q);
  if (mv.tool_length == nc::ToolLength::kRtcp) {
    const Vec3 tip = pred::rtcp_work_tip(f, n.pose.tip + n.correction);
    for (int k = 0; k < 3; ++k) work[static_cast<std::size_t>(k)] = tip[k];
  }
  nc::AxisVector end = mv.end;
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (written_axis(tp_, n, k)) end[static_cast<std::size_t>(k)] = work[static_cast<std::size_t>(k)];
  }
  return end;
}

Expected<nc::Toolpath> CorrectedProgram::toolpath(const std::vector<Node>& nodes, std::vector<std::size_t>& at) const {
  nc::Toolpath out = tp_;
  out.moves.clear();
  at.clear();
  std::size_t k = 0;
  for (std::size_t i = 0; i < tp_.moves.size(); ++i) {
    double from = 0;
    for (; k < nodes.size() && nodes[k].move == i; ++k) {
      nc::Move mv = tp_.moves[i];
      auto q = axes(mv, nodes[k]);
      if (!q) {
        return Error::at(program_.file, {program_.blocks[mv.block].line, 0},
                         fmt::format("the corrected point is out of reach: {}", q.error()));
      }
      // A point left where it is keeps its programmed end to the last digit (an expression's
      // value may have more digits than its letter's style; no word is written for it).
      const bool moved = nodes[k].moved();
      if (moved) mv.end = move_end(mv, nodes[k], *q);
      // As the corrected program will read: each written value rounded as it is written (an
      // increment under G91, from the piece before).
      const nc::AxisVector& start = out.moves.empty() ? tp_.start : out.moves.back().end;
      for (int a = 0; a < kin::kAxisCount; ++a) {
        if (!moved || !written_axis(tp_, nodes[k], a)) continue;
        double& v = mv.end[static_cast<std::size_t>(a)];
        v = emit::written_target(mv, a, v, start[static_cast<std::size_t>(a)],
                                 styles_.in_block(mv.block, kin::kAxisLetters[a]));
      }
      // An M code or the program end after the block stops the motion after its last piece only.
      if (nodes[k].fraction < 1) mv.flags &= ~nc::kStopAfter;
      if (mv.feed_mode == nc::FeedMode::kInverseTime && (nodes[k].fraction < 1 || from > 0)) {
        mv.feed /= nodes[k].fraction - from;  // the same time
        mv.feed = emit::written_inverse_time(mv.feed, styles_.in_block(mv.block, 'F'));
      }
      from = nodes[k].fraction;
      at.push_back(out.moves.size());
      out.moves.push_back(mv);
    }
    if (from == 0) {
      out.moves.push_back(tp_.moves[i]);
      // A rapid after a corrected point keeps the corrected words its block lacks.
      if (tp_.moves[i].kind == nc::MoveKind::kRapid && k > 0 && nodes[k - 1].move + 1 == i) {
        const nc::Move& corrected = out.moves[at.back()];
        for (int a = 0; a < kin::kAxisCount; ++a) {
          if (written_axis(tp_, nodes[k - 1], a) &&
              !program_.find_word(program_.blocks[tp_.moves[i].block], kin::kAxisLetters[a])) {
            out.moves.back().end[static_cast<std::size_t>(a)] = corrected.end[static_cast<std::size_t>(a)];
          }
        }
      }
    }
  }
  return out;
}

void CorrectedProgram::bound(Node& n) const {
  n.turn -= n.turn.dot(n.pose.axis) * n.pose.axis;  // a turn, not a stretch, of the axis
  if (n.correction.norm() > options_.cap_mm) n.correction *= options_.cap_mm / n.correction.norm();
  if (n.turn.norm() > options_.cap_rad) n.turn *= options_.cap_rad / n.turn.norm();
  n.at_limit = false;
  for (int halving = 0;; ++halving) {
    const auto q = axes(tp_.moves[n.move], n);
    if (q && !m_.limit_violation(*q)) break;
    n.at_limit = true;
    if (halving == options_.limit_halvings) {
      n.correction.setZero();
      n.turn.setZero();
      break;
    }
    n.correction *= 0.5;
    n.turn *= 0.5;
  }
}

emit::ProgramEdit CorrectedProgram::words(const nc::Toolpath& corrected, const std::vector<Node>& nodes,
                                          const std::vector<std::uint8_t>& writable) const {
  constexpr double kSame = 1e-9;  // [mm, rad]: the written values are rounded to 1e-4 or coarser
  emit::ProgramEdit edit;
  std::size_t c = 0, k = 0;  // the piece of `corrected`, the node
  for (std::size_t i = 0; i < tp_.moves.size(); ++i) {
    const nc::Move& mv = tp_.moves[i];
    const nc::Block& block = program_.blocks[mv.block];
    const bool incremental = (mv.flags & nc::kIncremental) != 0;
    const nc::AxisVector& programmed_start = i > 0 ? tp_.moves[i - 1].end : tp_.start;
    const std::size_t first_node = k;
    while (k < nodes.size() && nodes[k].move == i) ++k;
    const std::size_t pieces = std::max<std::size_t>(1, k - first_node);
    for (std::size_t piece = 0; piece < pieces; ++piece, ++c) {
      const nc::Move& cm = corrected.moves[c];
      const nc::AxisVector& start = c > 0 ? corrected.moves[c - 1].end : tp_.start;
      std::vector<emit::WordValue> values;
      auto word = [&](int a) {
        const auto u = static_cast<std::size_t>(a);
        values.push_back(emit::axis_word(mv, a, cm.end[u], start[u]));
      };
      const Node* n = k > first_node ? &nodes[first_node + piece] : nullptr;
      if (n && n->fraction < 1) {  // inserted: a copy of the block, every axis it writes set
        for (int a = 0; a < kin::kAxisCount; ++a) {
          if (written_axis(tp_, *n, a)) word(a);
        }
      } else if (writable[i]) {
        for (int a = 0; a < kin::kAxisCount; ++a) {
          if (!programmed_axis(tp_, a)) continue;
          const auto u = static_cast<std::size_t>(a);
          // Where the block's text takes the axis as it stands: its own value (absolute), or
          // the start plus its increment (G91; none where it lacks the word), the start being
          // where the piece before ends.
          const bool named = program_.find_word(block, kin::kAxisLetters[a]) != nullptr;
          double reaches = mv.end[u];
          if (!named || incremental) {
            reaches = piece > 0 ? start[u] + (named ? mv.end[u] - programmed_start[u] : 0.0)
                                : mv.end[u] + (c > 0 ? start[u] - tp_.moves[i - 1].end[u] : 0.0);
          }
          if (std::fabs(cm.end[u] - reaches) > kSame) word(a);
        }
      }
      if (pieces > 1 && mv.feed_mode == nc::FeedMode::kInverseTime) values.push_back(emit::inverse_time_word(cm.feed));
      if (values.empty()) continue;
      if (n && n->fraction < 1) {
        edit.insert_after(mv.block - 1, mv.block, values);
      } else {
        for (const emit::WordValue& w : values) edit.set(mv.block, w.letter, w.value);
      }
    }
  }
  return edit;
}

}  // namespace ndcomp::comp
