#include "ndcomp/compensator/compensate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <optional>
#include <string_view>

#include "ndcomp/core/units.hpp"
#include "ndcomp/estimator/estimate.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/predictor/interpolator.hpp"
#include "ndcomp/predictor/path.hpp"
#include "ndcomp/predictor/planner.hpp"
#include "ndcomp/predictor/simulate.hpp"

namespace ndcomp::comp {
namespace {

using est::Vec3;

constexpr int kLimitHalvings = 20;  // of a correction that would take an axis beyond its limit
// A corrected junction must allow kSlowShare of the speed the original program passes it with;
// where it does not, the node is drawn halfway to its neighbours' line, for at most
// kJunctionRounds rounds per iteration.
constexpr double kSlowShare = 0.98;
constexpr int kJunctionRounds = 8;
// An iteration up to kAcceptWorse times the best one's objective is stepped from (not reverted):
// the minimax ND MAX does not fall at every step (S-path on the end-to-end seed-3 machine:
// 94.8 % cut with 1.0 and 1.1, 97.0 % with 1.25; butterfly 96.7 / 96.6 / 97.6 %).
constexpr double kAcceptWorse = 1.25;
constexpr double kTurnDamping = 0.05;  // of the rotary axes' least squares: at most 10x the turn where singular

/// The first measure in which `it` is worse than the original's (beyond the allowance), or empty.
std::string worse_than(const Iteration& it, const Iteration& original, const NeverWorse& allowed) {
  const struct {
    const char* name;
    double value, before, allowed;
    const char* unit;
    double scale;
  } measures[] = {
      {"ND MAX", it.nd_max, original.nd_max, original.nd_max + allowed.max_mm, "mm", 1},
      {"ND RMS", it.nd_rms, original.nd_rms, original.nd_rms * (1 + allowed.rms_share), "mm", 1},
      {"classical MAX", it.classic_max, original.classic_max, original.classic_max + allowed.max_mm, "mm", 1},
      {"classical RMS", it.classic_rms, original.classic_rms, original.classic_rms * (1 + allowed.rms_share), "mm", 1},
      {"orientation MAX", it.orientation_max_rad, original.orientation_max_rad,
       original.orientation_max_rad + allowed.orientation_rad, "deg", 1 / units::kRadPerDeg},
  };
  for (const auto& m : measures) {
    if (!(m.value <= m.allowed)) {
      return fmt::format("{} {:.6f} -> {:.6f} {}", m.name, m.before * m.scale, m.value * m.scale, m.unit);
    }
  }
  return {};
}

/// What the compensation minimises, of one prediction (lower is better); `original` is
/// iteration 0's.
double objective_of(Objective objective, const Iteration& it, const Iteration& original) {
  switch (objective) {
    case Objective::kNd:
      return it.nd_max;
    case Objective::kClassic:
      return it.classic_max;
    case Objective::kPart:
      break;
  }
  auto share = [](double value, double before) { return before > 0 ? value / before : value; };
  return std::max(share(it.classic_max, original.classic_max), share(it.nd_max, original.nd_max));
}

/// A point of the program that the correction moves: the end of a linear feed move, or a point
/// inserted inside one (at `fraction` of it). Where the machine stops at a move's end every axis
/// reaches its command at rest, so that point is met exactly and held (`pinned`).
struct Node {
  std::size_t move = 0;   ///< index into the original Toolpath::moves
  double fraction = 1;    ///< of the move's path parameter
  bool pinned = false;
  kin::JointVector q = kin::JointVector::Zero();  ///< programmed axes
  double tool_mm = 0;                             ///< its tool's length (pred::Segment::tool_mm)
  kin::ToolPose pose;                             ///< programmed tool pose
  est::PathPosition place;                        ///< where it lies along the ideal path
  Vec3 correction = Vec3::Zero();                 ///< added to the programmed tool tip
  Vec3 turn = Vec3::Zero();                       ///< added to the programmed tool axis (then made unit)
  bool at_limit = false;                          ///< its correction was held back at an axis limit
};

/// A vector field along each run of the ideal path, by length along it: the errors for
/// attribution, or the corrections for their averaging. Along runs, not pieces: where the path
/// turns sharply in short blocks (the butterfly's lobe tips) every block is a piece of its own,
/// and an average within pieces would average nothing there.
struct ErrorProfile {
  std::vector<std::vector<std::pair<double, Vec3>>> runs;

  /// From (place, value) pairs get(i), i < count, in any order.
  template <class Get>
  ErrorProfile(std::size_t run_count, std::size_t count, Get get) : runs(run_count) {
    for (std::size_t i = 0; i < count; ++i) {
      const auto [place, value] = get(i);
      runs[place.run].emplace_back(place.s, value);
    }
    for (auto& run : runs) {
      std::stable_sort(run.begin(), run.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    }
  }

  /// The error where the tool passes place s of a run (linear between the samples around it);
  /// zero where no sample passed.
  [[nodiscard]] Vec3 at(std::uint32_t run, double u) const {
    const auto& p = runs[run];
    if (p.empty()) return Vec3::Zero();
    const auto it = std::lower_bound(p.begin(), p.end(), u, [](const auto& e, double v) { return e.first < v; });
    if (it == p.begin()) return p.front().second;
    if (it == p.end()) return p.back().second;
    const auto& [u1, e1] = *it;
    const auto& [u0, e0] = *(it - 1);
    const double w = u1 > u0 ? (u - u0) / (u1 - u0) : 0.0;
    return e0 + w * (e1 - e0);
  }

  [[nodiscard]] Vec3 at(const est::PathPosition& p) const { return at(p.run, p.s); }

  /// Averaged with triangular weights over +-half_width around f, within [lo, hi] of its run.
  [[nodiscard]] Vec3 smoothed(const est::PathPosition& f, double half_width, double lo, double hi) const {
    Vec3 sum = Vec3::Zero();
    double weight = 0;
    for (int i = -4; i <= 4; ++i) {
      const double u = f.s + half_width * i / 4.0;
      if (u < lo || u > hi) continue;
      const double c = 5 - std::abs(i);
      sum += c * at(f.run, u);
      weight += c;
    }
    return sum / weight;
  }

  /// Where the error between two nodes of a run strays farthest from the straight line
  /// between its values at them: (deviation, s); deviation 0 where no sample lies between.
  [[nodiscard]] std::pair<double, double> bulge(std::uint32_t run, double ua, double ub) const {
    const auto& p = runs[run];
    const Vec3 ea = at(run, ua), eb = at(run, ub);
    std::pair<double, double> worst{0.0, ua};
    auto it = std::upper_bound(p.begin(), p.end(), ua, [](double v, const auto& e) { return v < e.first; });
    for (; it != p.end() && it->first < ub; ++it) {
      const double w = (it->first - ua) / (ub - ua);
      const double d = (it->second - (ea + w * (eb - ea))).norm();
      if (d > worst.first) worst = {d, it->first};
    }
    return worst;
  }
};

/// Whether the program names axis a anywhere: the corrected program writes no other letter (a
/// 3-axis program is corrected with X Y Z alone).
bool programmed_axis(const nc::Toolpath& tp, int a) { return (tp.axes_used >> a & 1) != 0; }

/// Whether a copy of the block before it moves the tool and does nothing else: only axis words,
/// F, and G codes of motion, plane, units, feed and distance mode, work offset and path
/// control without a P (an inserted point is written as a copy of its block: an M, S, T, a
/// dwell or an offset change would be done twice).
bool repeatable(const nc::Program& program, const nc::Block& b) {
  static constexpr double kModalCodes[] = {0, 1, 17, 18, 19, 21, 40, 49, 54, 55, 56, 57, 58, 59, 61, 64, 90, 93, 94};
  for (const nc::Word* w = program.begin_words(b); w != program.end_words(b); ++w) {
    if (std::string_view("NXYZABCF").find(w->letter) != std::string_view::npos) continue;
    if (w->letter != 'G' || !w->is_literal() ||
        std::find(std::begin(kModalCodes), std::end(kModalCodes), w->value) == std::end(kModalCodes)) {
      return false;
    }
  }
  return true;
}

/// The stretch of its run between the stops around each node (a stop: its own place): what
/// the averages may mix. Across a stop the errors are of another motion (the plunge before a
/// contour).
std::vector<std::pair<double, double>> stretches(const est::IdealPath& ideal, const std::vector<Node>& nodes) {
  std::vector<std::pair<double, double>> out(nodes.size());
  double lo = 0;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (k > 0 && nodes[k - 1].place.run != nodes[k].place.run) lo = 0;
    if (nodes[k].pinned) lo = nodes[k].place.s;
    out[k].first = lo;
  }
  double hi = 0;
  for (std::size_t k = nodes.size(); k-- > 0;) {
    if (k + 1 == nodes.size() || nodes[k + 1].place.run != nodes[k].place.run) hi = ideal.run_length(nodes[k].place.run);
    if (nodes[k].pinned) hi = nodes[k].place.s;
    out[k].second = hi;
  }
  return out;
}

constexpr std::size_t kNoMove = static_cast<std::size_t>(-1);

/// Which moves can take words of their own: the one move of its block, a line or a rapid (an
/// arc's start would leave its circle; a block of several moves has one text for all), not in
/// polar words (LinuxCNC takes no X or Y beside @ and ^), and under G91 only where it starts at
/// the end of the move before in the same work frame (its increments count from there).
std::vector<std::uint8_t> writable_moves(const nc::Program& program, const nc::Toolpath& tp) {
  std::vector<std::uint32_t> moves_of_block(program.blocks.size(), 0);
  for (const nc::Move& mv : tp.moves) ++moves_of_block[mv.block];
  std::vector<std::uint8_t> out(tp.moves.size(), 0);
  for (std::size_t j = 0; j < tp.moves.size(); ++j) {
    const nc::Move& mv = tp.moves[j];
    const nc::Block& b = program.blocks[mv.block];
    const bool polar = program.find_word(b, '@') || program.find_word(b, '^');
    const std::uint16_t frame_before = j > 0 ? tp.moves[j - 1].frame : 0;
    out[j] = moves_of_block[mv.block] == 1 && (mv.kind == nc::MoveKind::kLinear || mv.kind == nc::MoveKind::kRapid) &&
             !polar && (!(mv.flags & nc::kIncremental) || mv.frame == frame_before);
  }
  return out;
}

/// Where the words a corrected point at the end of move i writes return to their programmed
/// values. They carry over to the next move where its block lacks them (a "G01 Y5" after a
/// corrected "G01 X10 Y3" keeps the corrected X): a feed move next gets them back at once; a
/// rapid next (a retract) keeps them, so that it leaves the corrected point in its programmed
/// direction (a retract along Z stays along Z), and the move after it gets them back, where the
/// tool is clear. kNoMove where the program ends first; nullopt where that move cannot be
/// written, and the point stays as programmed.
std::optional<std::size_t> restoring_move(const nc::Toolpath& tp, const std::vector<std::uint8_t>& writable,
                                          std::size_t i) {
  std::size_t j = i + 1;
  if (j < tp.moves.size() && tp.moves[j].kind == nc::MoveKind::kRapid) {
    if (!writable[j]) return std::nullopt;
    ++j;
  }
  if (j >= tp.moves.size()) return kNoMove;
  if (!writable[j]) return std::nullopt;
  return j;
}

/// Each programmed point's place along the ideal path: its own vertex where the ideal path is
/// the program's own (not the nearest point: a closed contour passes its start twice); on a
/// design curve the nearest point walked to from the point before (from the nearest of the
/// whole curve at the start of each feed run), for the same reason.
std::vector<est::PathPosition> point_places(const est::IdealPath& ideal, const pred::ProgrammedPath& programmed,
                                            bool own) {
  std::vector<est::PathPosition> out(programmed.tips.size());
  est::Foot foot;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (own) {
      foot = ideal.vertex(i);
    } else {
      const bool run_start = i == 0 || std::binary_search(programmed.breaks.begin(), programmed.breaks.end(), i);
      foot = run_start ? ideal.foot(programmed.tips[i]) : ideal.follow(programmed.tips[i], foot);
    }
    out[i] = ideal.position(foot);
  }
  return out;
}

/// The node at `fraction` of a move's segment, on the programmed path at `place`.
Node node_on(const kin::Machine& m, const pred::Segment& g, double fraction, const est::PathPosition& place) {
  Node n;
  n.move = g.move;
  n.fraction = fraction;
  n.q = fraction >= 1 ? g.q1 : pred::axes_at(m, g, fraction * g.length);
  n.tool_mm = g.tool_mm;
  n.pose = kin::forward(m, n.q, n.tool_mm);
  n.place = place;
  return n;
}

/// The machine axes of a node's corrected pose: X Y Z for the corrected tool tip, the rotary
/// axes as programmed or turned; or why the pose is out of reach.
Expected<kin::JointVector> corrected_axes(const kin::Machine& m, const nc::Toolpath& tp, const nc::Move& mv,
                                          const Node& n) {
  kin::JointVector target = n.q;
  const bool turned = !n.turn.isZero();
  Vec3 axis = n.pose.axis;
  if (turned) {
    // The rotary axes by damped least squares on d(axis)/dq: near a singular pose (the tool
    // along a rotary axis) a small turn would otherwise swing that axis round (a 0.08 deg turn
    // of a vertical tool took C through tens of degrees); there the turn is only partly made.
    // Only the rotary axes the program names turn.
    Eigen::Matrix3d j = kin::jacobian(m, n.q).block<3, 3>(3, 3);
    for (int a = kin::kA; a < kin::kAxisCount; ++a) {
      if (!programmed_axis(tp, a)) j.col(a - kin::kA).setZero();
    }
    const Vec3 wanted = (n.pose.axis + n.turn).normalized() - n.pose.axis;
    target.tail<3>() += j.transpose() * (j * j.transpose() + kTurnDamping * kTurnDamping * Eigen::Matrix3d::Identity())
                                            .ldlt().solve(wanted);
    axis = kin::forward(m, target).axis;
  }
  if (turned || (mv.tool_length != nc::ToolLength::kRtcp && !n.correction.isZero())) {
    kin::InverseOptions io;
    io.check_limits = false;  // the step keeps the axes within their limits
    io.tool_length_mm = n.tool_mm;
    const auto sol = kin::inverse(m, {n.pose.tip + n.correction, axis}, target, io);
    if (!sol) return Error{sol.error()};
    for (int a = 0; a < 3; ++a) {
      if (programmed_axis(tp, a)) target[a] = sol->q[a];  // the rotary axes as programmed, or as turned above
    }
  }
  return target;
}

/// Whether the corrected program writes axis a of a node: a linear axis the program names, a
/// rotary one it names where the node turns the tool axis or splits its move.
bool written_axis(const nc::Toolpath& tp, const Node& n, int a) {
  return programmed_axis(tp, a) && (a < 3 || n.fraction < 1 || !n.turn.isZero());
}

/// A node's move piece ending at machine axes q, in the move's work coordinates (X Y Z as
/// programmed under RTCP: the tool tip), in the axes it writes.
nc::AxisVector move_end(const kin::Machine& m, const nc::Toolpath& tp, const nc::Move& mv, const Node& n,
                        const kin::JointVector& q) {
  const nc::Frame& f = tp.frames[mv.frame];
  nc::AxisVector work = pred::work_of(m, f, q);
  if (mv.tool_length == nc::ToolLength::kRtcp) {
    for (int k = 0; k < 3; ++k) work[static_cast<std::size_t>(k)] = n.pose.tip[k] + n.correction[k] - f.origin[static_cast<std::size_t>(k)];
  }
  nc::AxisVector end = mv.end;
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (written_axis(tp, n, k)) end[static_cast<std::size_t>(k)] = work[static_cast<std::size_t>(k)];
  }
  return end;
}


emit::WordModes word_modes(const nc::Move& mv) {
  return {(mv.flags & nc::kInch) != 0, (mv.flags & nc::kIncremental) != 0};
}

/// The corrected program's words: wherever the text as it stands would not take an axis to the
/// end the corrected moves reach (a corrected point, a retract's carried-over word, the return
/// to the programmed value after it), that axis' word in its block's units and distance mode;
/// for each point inserted inside a move a block before it, written like it; and F of a move
/// split under G93 (the same time for each piece). `corrected` holds the original's moves
/// with each one's nodes (`nodes`, in move order) as its pieces.
emit::ProgramEdit corrected_words(const nc::Program& program, const nc::Toolpath& corrected, const nc::Toolpath& tp,
                                  const std::vector<Node>& nodes, const std::vector<std::uint8_t>& writable) {
  constexpr double kSame = 1e-9;  // [mm, rad]: the written values are rounded to 1e-4 or coarser
  emit::ProgramEdit edit;
  std::size_t c = 0, k = 0;  // the piece of `corrected`, the node
  for (std::size_t i = 0; i < tp.moves.size(); ++i) {
    const nc::Move& mv = tp.moves[i];
    const nc::Block& block = program.blocks[mv.block];
    const emit::WordModes modes = word_modes(mv);
    const nc::AxisVector& programmed_start = i > 0 ? tp.moves[i - 1].end : tp.start;
    const std::size_t first_node = k;
    while (k < nodes.size() && nodes[k].move == i) ++k;
    const std::size_t pieces = std::max<std::size_t>(1, k - first_node);
    for (std::size_t piece = 0; piece < pieces; ++piece, ++c) {
      const nc::Move& cm = corrected.moves[c];
      const nc::AxisVector& start = c > 0 ? corrected.moves[c - 1].end : tp.start;
      std::vector<emit::WordValue> values;
      auto word = [&](int a) {
        const auto u = static_cast<std::size_t>(a);
        values.push_back({kin::kAxisLetters[a], emit::axis_word(a, cm.end[u], start[u], modes)});
      };
      const Node* n = k > first_node ? &nodes[first_node + piece] : nullptr;
      if (n && n->fraction < 1) {  // inserted: a copy of the block, every axis it writes set
        for (int a = 0; a < kin::kAxisCount; ++a) {
          if (written_axis(tp, *n, a)) word(a);
        }
      } else if (writable[i]) {
        for (int a = 0; a < kin::kAxisCount; ++a) {
          if (!programmed_axis(tp, a)) continue;
          const auto u = static_cast<std::size_t>(a);
          // Where the block's text takes the axis as it stands: its own value (absolute), or
          // the start plus its increment (G91; none where it lacks the word), the start being
          // where the piece before ends.
          const bool named = program.find_word(block, kin::kAxisLetters[a]) != nullptr;
          double reaches = mv.end[u];
          if (!named || modes.incremental) {
            reaches = piece > 0 ? start[u] + (named ? mv.end[u] - programmed_start[u] : 0.0)
                                : mv.end[u] + (c > 0 ? start[u] - tp.moves[i - 1].end[u] : 0.0);
          }
          if (std::fabs(cm.end[u] - reaches) > kSame) word(a);
        }
      }
      if (pieces > 1 && mv.feed_mode == nc::FeedMode::kInverseTime) values.push_back({'F', emit::inverse_time_word(cm.feed)});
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

}  // namespace

est::IdealPath ideal_path(const pred::ProgrammedPath& programmed) {
  return {programmed.tips, programmed.axes, {}, programmed.breaks};
}

Expected<est::IdealPath> ideal_path(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m) {
  auto path = pred::build_path(program, tp, m);
  if (!path) return Error{path.error()};
  const pred::ProgrammedPath programmed = pred::programmed_path(m, *path);
  if (programmed.tips.empty()) return pred::no_feed_moves(program.file);
  return ideal_path(programmed);
}

Expected<Measurement> measure(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                              const est::IdealPath& ideal, const std::function<void(const kin::TraceSample&)>& each) {
  // Without a feed move there is no path to hold against the ideal one.
  const bool feeds = std::any_of(tp.moves.begin(), tp.moves.end(), [](const nc::Move& mv) {
    return mv.kind != nc::MoveKind::kRapid && mv.kind != nc::MoveKind::kDwell;
  });
  if (!feeds) return pred::no_feed_moves(program.file);
  est::ToolSamples samples;
  const auto summary = pred::simulate(program, tp, m, [&](const kin::TraceSample& s) {
    if (s.rapid) return;
    samples.add(s);
    if (each) each(s);
  });
  if (!summary) return Error{summary.error()};
  return measure_samples(ideal, std::move(samples), summary->duration_s);
}

Measurement measure_samples(const est::IdealPath& ideal, est::ToolSamples samples, double duration_s) {
  Measurement out;
  out.samples = std::move(samples);
  out.duration_s = duration_s;
  est::EstimateOptions eo;
  eo.final_only = true;  // one placement of the ideal path: the form of the whole contour
  out.estimate = est::estimate(ideal, out.samples, eo);
  const est::ErrorStats st = est::error_stats(out.estimate.samples);
  Iteration& it = out.figures;
  it.nd_max = st.nd.max;
  it.nd_rms = st.nd.rms;
  it.classic_max = st.classic.max;
  it.classic_rms = st.classic.rms;
  it.orientation_max_rad = st.orientation_rad.max;
  it.orientation_rms_rad = st.orientation_rad.rms;
  it.form_error_mm = 2 * out.estimate.xi;
  const est::RigidTransform& placement = out.estimate.m;
  it.placement_rad = Eigen::AngleAxisd(placement.rotation()).angle();
  for (std::uint32_t piece = 0; piece < ideal.pieces(); ++piece) {
    for (const double u : {0.0, ideal.length(piece)}) {
      const Vec3 p = ideal.point(piece, u);
      it.placement_mm = std::max(it.placement_mm, (placement.apply(p) - p).norm());
    }
  }
  return out;
}

Expected<Compensation> compensate(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                                  const CompensateOptions& options) {
  auto path = pred::build_path(program, tp, m);
  if (!path) return Error{path.error()};
  // The tool axis is turned only where the program names a rotary axis to turn it with.
  const bool correct_orientation =
      options.correct_orientation && (programmed_axis(tp, kin::kA) || programmed_axis(tp, kin::kB) || programmed_axis(tp, kin::kC));
  const pred::ProgrammedPath programmed = pred::programmed_path(m, *path);
  if (programmed.tips.empty()) return pred::no_feed_moves(program.file);
  std::optional<est::IdealPath> own;
  if (!options.ideal) own.emplace(ideal_path(programmed));
  const est::IdealPath& ideal = options.ideal ? *options.ideal : *own;
  const std::vector<est::PathPosition> places = point_places(ideal, programmed, options.ideal == nullptr);
  auto place_of = [&](std::size_t point) { return places[point]; };

  // One node at the end of every linear feed move (arcs keep their programmed geometry), in
  // program order; inserted nodes join them, sorted by (move, fraction). Only where the block
  // makes that one move and no other: the corrected words are the block's, and a block run
  // twice (a subprogram called twice) or making several moves (a canned cycle) has one text
  // for all of them.
  const std::vector<std::uint8_t> writable = writable_moves(program, tp);
  std::vector<Node> nodes;
  std::vector<std::size_t> segment_of(tp.moves.size(), 0);
  for (std::size_t i = 0; i < path->segments.size(); ++i) {
    const pred::Segment& g = path->segments[i];
    segment_of[g.move] = i;
    const nc::Move& mv = tp.moves[g.move];
    // Feed lines only: a rapid is never corrected (nor is the start of the feed run after it).
    if (!writable[g.move] || g.rapid || mv.kind != nc::MoveKind::kLinear) continue;
    // Only where the words it writes can return to their programmed values after it (the
    // demo's retract before a subprogram run twice cannot).
    if (!restoring_move(tp, writable, g.move)) continue;
    Node n = node_on(m, g, 1.0, place_of(programmed.ends[i]));
    n.pinned = g.stop_at_end;
    nodes.push_back(n);
  }

  // Blocks of one move only can be split, and only those a copy of which does nothing but move.
  std::vector<std::uint8_t> splittable(tp.moves.size(), 0);
  for (std::size_t i = 0; i < tp.moves.size(); ++i) {
    const std::uint32_t b = tp.moves[i].block;
    splittable[i] = b > 0 && writable[i] && repeatable(program, program.blocks[b]);
  }
  emit::StyleBook styles(program, corrected_decimals(tp));  // as corrected_text writes
  auto where = [&](const Node& n) { return fmt::format("{}:{}", program.file, program.blocks[tp.moves[n.move].block].line); };
  // The program with the present corrections: each move with nodes inside it split at them;
  // `at` gets the index of each node's move in it.
  auto corrected_toolpath = [&](std::vector<std::size_t>& at) -> Expected<nc::Toolpath> {
    nc::Toolpath out = tp;
    out.moves.clear();
    at.clear();
    std::size_t k = 0;
    for (std::size_t i = 0; i < tp.moves.size(); ++i) {
      double from = 0;
      for (; k < nodes.size() && nodes[k].move == i; ++k) {
        nc::Move mv = tp.moves[i];
        auto q = corrected_axes(m, tp, mv, nodes[k]);
        if (!q) return Error{fmt::format("{}: error: the corrected point is out of reach: {}", where(nodes[k]), q.error())};
        // A point left where it is keeps its programmed end to the last digit (an expression's
        // value may have more digits than its letter's style; no word is written for it).
        const bool moved = nodes[k].fraction < 1 || !nodes[k].correction.isZero() || !nodes[k].turn.isZero();
        if (moved) mv.end = move_end(m, tp, mv, nodes[k], *q);
        // As the corrected program will read: each written value rounded as it is written (an
        // increment under G91, from the piece before).
        const nc::AxisVector& start = out.moves.empty() ? tp.start : out.moves.back().end;
        for (int a = 0; a < kin::kAxisCount; ++a) {
          if (!moved || !written_axis(tp, nodes[k], a)) continue;
          double& v = mv.end[static_cast<std::size_t>(a)];
          v = emit::written_target(a, v, start[static_cast<std::size_t>(a)], word_modes(mv),
                                   styles.in_block(mv.block, kin::kAxisLetters[a]));
        }
        // An M code or the program end after the block stops the motion after its last piece only.
        if (nodes[k].fraction < 1) mv.flags &= ~nc::kStopAfter;
        if (mv.feed_mode == nc::FeedMode::kInverseTime && (nodes[k].fraction < 1 || from > 0)) {
          mv.feed /= nodes[k].fraction - from;  // the same time
          mv.feed = emit::written_inverse_time(mv.feed, styles.in_block(mv.block, 'F'));
        }
        from = nodes[k].fraction;
        at.push_back(out.moves.size());
        out.moves.push_back(mv);
      }
      if (from == 0) {
        out.moves.push_back(tp.moves[i]);
        // A rapid after a corrected point keeps the corrected words its block lacks.
        if (tp.moves[i].kind == nc::MoveKind::kRapid && k > 0 && nodes[k - 1].move + 1 == i) {
          const nc::Move& corrected = out.moves[at.back()];
          for (int a = 0; a < kin::kAxisCount; ++a) {
            if (written_axis(tp, nodes[k - 1], a) && !program.find_word(program.blocks[tp.moves[i].block], kin::kAxisLetters[a])) {
              out.moves.back().end[static_cast<std::size_t>(a)] = corrected.end[static_cast<std::size_t>(a)];
            }
          }
        }
      }
    }
    return out;
  };

  // A node's correction within its caps and the axis limits: a correction that would take an
  // axis beyond its limit is halved until it does not (and counted).
  auto bound = [&](Node& n) {
    n.turn -= n.turn.dot(n.pose.axis) * n.pose.axis;  // a turn, not a stretch, of the axis
    if (n.correction.norm() > options.cap_mm) n.correction *= options.cap_mm / n.correction.norm();
    if (n.turn.norm() > options.cap_rad) n.turn *= options.cap_rad / n.turn.norm();
    n.at_limit = false;
    for (int halving = 0;; ++halving) {
      const auto q = corrected_axes(m, tp, tp.moves[n.move], n);
      if (q && !m.limit_violation(*q)) break;
      n.at_limit = true;
      if (halving == kLimitHalvings) {
        n.correction.setZero();
        n.turn.setZero();
        break;
      }
      n.correction *= 0.5;
      n.turn *= 0.5;
    }
  };
  // The speed the original program passes each node with: what its corrected junction must
  // still allow.
  std::vector<pred::SCurve> original_profiles;  // of the plan, only these are needed
  {
    auto plan = pred::plan_feed(*path, m);
    if (!plan) return Error{plan.error()};
    original_profiles = std::move(plan->profiles);
  }
  auto original_speed = [&](const Node& n) {
    const std::size_t i = segment_of[n.move];
    const pred::SCurve& c = original_profiles[i];
    return n.fraction >= 1 ? c.at(c.duration()).velocity : c.speed_at_position(n.fraction * path->segments[i].length);
  };
  // The free nodes whose corrected junction allows less speed than the original passes them
  // with: there the correction would slow the feed (or stop it), and the changed timing changes
  // the errors it corrects. `cuts`: the feed repairs of the corrected path, found by
  // interpolating it in the first round of an iteration and kept for its later rounds (they
  // move nodes a little, not the path's segments; the next prediction repairs the feed anew).
  auto slowed_junctions = [&](std::optional<pred::FeedCuts>& cuts) {
    std::vector<std::size_t> slowed, moves;
    auto corrected = corrected_toolpath(moves);
    if (!corrected) return slowed;  // out of reach: the next prediction says where
    // The junction cap at each move's end, planned as the interpolator reads the path (NaN: a
    // move without a segment, or the last one's).
    pred::PathBuilder source(program, *corrected, m);
    if (!cuts) {
      auto found = pred::feed_cuts(source, m);
      if (!found) return slowed;
      cuts = std::move(*found);
      source.rewind();
    }
    pred::FeedPlanner planner(source, m, *cuts);
    std::vector<double> cap(corrected->moves.size(), std::numeric_limits<double>::quiet_NaN());
    pred::PlannedSegment planned;
    std::size_t last = cap.size();
    for (;;) {
      auto more = planner.next(planned);
      if (!more) return slowed;
      if (!*more) break;
      last = planned.segment.move;
      cap[last] = planned.junction_cap;
    }
    if (last < cap.size()) cap[last] = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      if (nodes[k].pinned || std::isnan(cap[moves[k]])) continue;
      if (cap[moves[k]] < kSlowShare * original_speed(nodes[k])) slowed.push_back(k);
    }
    return slowed;
  };

  Compensation out;
  std::vector<Node> best = nodes;
  double best_objective = std::numeric_limits<double>::infinity();
  double gain = options.gain;
  est::ToolSamples base_samples, best_samples;  // the prediction the next step is taken from; the best one
  std::vector<Vec3> reference_tips;  // the original program's command tool tips, in time
  est::RigidTransform target, best_target;  // identity
  std::vector<std::size_t> at, best_at;
  for (int iteration = 0; iteration <= options.iterations; ++iteration) {
    auto corrected = corrected_toolpath(at);
    if (!corrected) return Error{corrected.error()};
    // Predict it and measure against the original ideal path.
    auto measured = measure(program, *corrected, m, ideal);
    if (!measured && iteration == 0) return Error{measured.error()};
    Iteration it;
    est::ToolSamples samples;
    est::Estimate e;
    if (measured) {
      it = measured->figures;
      samples = std::move(measured->samples);
      e = std::move(measured->estimate);
    } else {
      // The corrected program cannot be run as planned (the interpolator cannot keep an axis
      // within its limits where the correction bends the path): a much worse iteration.
      it.not_predicted = measured.error();
      it.nd_max = it.nd_rms = it.classic_max = it.classic_rms = std::numeric_limits<double>::infinity();
      it.orientation_max_rad = it.orientation_rms_rad = it.form_error_mm = std::numeric_limits<double>::infinity();
    }
    for (const Node& n : nodes) {
      it.largest_correction_mm = std::max(it.largest_correction_mm, n.correction.norm());
      it.largest_turn_rad = std::max(it.largest_turn_rad, n.turn.norm());
      it.capped += n.correction.norm() >= options.cap_mm - 1e-12 || n.turn.norm() >= options.cap_rad - 1e-12 ? 1 : 0;
      it.inserted += n.fraction < 1 ? 1 : 0;
      it.at_limit += n.at_limit ? 1 : 0;
    }
    const Iteration& original = out.iterations.empty() ? it : out.iterations.front();
    it.worse = worse_than(it, original, options.never_worse);
    const double objective = objective_of(options.objective, it, original);
    out.iterations.push_back(it);
    if (options.progress) options.progress(out.iterations.size() - 1, static_cast<std::size_t>(options.iterations));
    // Only a prediction worse in no measure may be written; a step may be taken from any.
    const bool better = objective < best_objective && it.worse.empty();
    if (better) {
      best_objective = objective;
      out.best = out.iterations.size() - 1;
      best = nodes;
      best_at = at;
      out.toolpath = std::move(*corrected);
      if (iteration == 0 && options.invert_tracking) reference_tips = samples.command;
    }
    if (better || objective < kAcceptWorse * best_objective) {
      // The next step is taken from this prediction. Its target: the ideal path itself
      // (classic), or placed where this prediction fits it best (ND). Measured against holding
      // the uncompensated path's placement: S-path ND MAX 0.0071 against 0.0141 mm after 8
      // iterations.
      if (options.objective == Objective::kNd) target = e.m;
      base_samples = std::move(samples);
      if (better) {
        best_samples = base_samples;
        best_target = target;
      }
    } else {
      // Much worse: back to the best corrections, and a smaller step from there.
      gain /= 2;
      if (gain < options.gain / 8) break;  // no further improvement
      nodes = best;
      base_samples = best_samples;
      target = best_target;
    }
    const Iteration& best_figures = out.iterations[out.best];
    const double reached_mm = options.objective == Objective::kNd ? best_figures.nd_max
                                                                   : std::max(best_figures.nd_max, best_figures.classic_max);
    if (reached_mm <= options.tolerance_mm || iteration == options.iterations) break;

    // Each node moves against the error found where the predicted tool passes it: towards
    // M C (ND) or towards C itself (classic).
    // And its tool axis towards the ideal one there (turned by M's rotation under ND).
    const std::vector<est::Deviation> dev = est::deviations(ideal, base_samples.actual, target);
    const Eigen::Matrix3d rotation = target.rotation();
    const ErrorProfile profile(ideal.runs(), dev.size(), [&](std::size_t i) {
      if (!options.invert_tracking) return std::pair{ideal.position(dev[i].foot), dev[i].e};
      // The whole tracking error instead: to where the original program's command was at that
      // time (for the comparison the issue asks for; lag along the path included).
      const Vec3& reference = reference_tips[std::min(i, reference_tips.size() - 1)];
      return std::pair{ideal.position(dev[i].foot), Vec3(reference - base_samples.actual[i])};
    });
    const ErrorProfile turns(ideal.runs(), correct_orientation ? dev.size() : 0, [&](std::size_t i) {
      const est::Foot& f = dev[i].foot;
      return std::pair{ideal.position(f), Vec3(rotation * ideal.axis(f.piece, f.u) - base_samples.actual_axis[i])};
    });
    // Where the error between two nodes of one move bends away from the straight line between
    // its values at them by more than the tolerance, a node is inserted where it strays most:
    // nodes at the block ends alone cannot follow it (the start from rest after a stop).
    std::vector<Node> grown;
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      const Node& n = nodes[k];
      const std::size_t i = segment_of[n.move];
      const pred::Segment& g = path->segments[i];
      // The node the move piece starts from: the one before in the same move, or the end of
      // the move before (none after an arc or a dwell: the piece starts at its programmed start).
      const Node* prev = k > 0 && (nodes[k - 1].move == n.move || nodes[k - 1].move + 1 == n.move) ? &nodes[k - 1] : nullptr;
      const double from = prev && prev->move == n.move ? prev->fraction : 0.0;
      const bool known_start = prev || (i > 0 && programmed.ends[i - 1] != pred::ProgrammedPath::kNoPoint);
      const est::PathPosition start = prev ? prev->place : known_start ? place_of(programmed.ends[i - 1]) : n.place;
      // Between two stops too: there only inserted nodes can move the path (LinuxCNC's
      // xyzac_switchkins_test_2, whose every block is one: ND MAX 0.163 -> 0.161 mm without,
      // 0.081 mm with; the S-path's plunge: 97.4 % -> 98.6 % cut).
      // No inserted block shorter than the controller runs in its block time at the move's
      // fastest (a real controller slows the feed for shorter blocks).
      const double fastest = g.measure == pred::Segment::Measure::kLength ? g.limits.velocity : 0.0;
      const double spacing = std::max(options.insert_spacing_mm, m.interpolator.block_time_s * fastest);
      if (options.insert_tolerance_mm > 0 && !g.rapid && splittable[n.move] && known_start &&
          start.run == n.place.run && n.place.s - start.s > 2 * spacing) {
        const auto [deviation, u] = profile.bulge(n.place.run, start.s + spacing, n.place.s - spacing);
        if (deviation > options.insert_tolerance_mm) {
          const double w = (u - start.s) / (n.place.s - start.s);
          Node inserted = node_on(m, g, from + w * (n.fraction - from), {n.place.run, u});
          const Vec3 before = prev ? prev->correction : Vec3::Zero();
          inserted.correction = before + w * (n.correction - before);  // the corrected path as it was
          const Vec3 turned = prev ? prev->turn : Vec3::Zero();
          inserted.turn = turned + w * (n.turn - turned);
          grown.push_back(inserted);
        }
      }
      grown.push_back(n);
    }
    nodes = std::move(grown);
    // The step of each node: the error around it, averaged over +-smoothing_mm of path. A
    // jagged correction of short blocks turns their junctions, the look-ahead slows down for
    // it, and the changed timing changes the very errors it corrects.
    const std::vector<std::pair<double, double>> stretch = stretches(ideal, nodes);
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      Node& n = nodes[k];
      if (n.pinned) {
        // Met exactly at rest: held on the ideal path itself (classic), or put where the best
        // placement M C of the path has it (ND: the form is free of where the whole path lies).
        // Not from the errors around it: they are those of the motions into and out of it.
        if (options.objective == Objective::kNd) {
          n.correction = target.apply(n.pose.tip) - n.pose.tip;
          if (correct_orientation) n.turn = rotation * n.pose.axis - n.pose.axis;
        }
        continue;
      }
      // The tool axis first: its turn moves the table, and with it the tool tip, so the tip's
      // first step waits for the turn's (S-path ND MAX after 8 iterations 0.0048 against 0.0122
      // mm), and the turn takes a share of the tip's gain (0.5: 0.0048 mm; 1: 0.0101 mm).
      if (!(correct_orientation && iteration == 0)) {
        n.correction += gain * profile.smoothed(n.place, options.smoothing_mm, stretch[k].first, stretch[k].second);
      }
      n.turn += options.turn_gain * gain * turns.smoothed(n.place, options.smoothing_mm, stretch[k].first, stretch[k].second);
    }
    // The corrections themselves averaged alike (the pinned ones hold): what the step leaves
    // uneven between short blocks would turn their junctions into corners.
    const ErrorProfile field(ideal.runs(), nodes.size(), [&](std::size_t k) { return std::pair{nodes[k].place, nodes[k].correction}; });
    const ErrorProfile turn_field(ideal.runs(), nodes.size(), [&](std::size_t k) { return std::pair{nodes[k].place, nodes[k].turn}; });
    for (std::size_t k = 0; k < nodes.size(); ++k) {
      Node& n = nodes[k];
      if (!n.pinned) {
        n.correction = field.smoothed(n.place, options.smoothing_mm, stretch[k].first, stretch[k].second);
        n.turn = turn_field.smoothed(n.place, options.smoothing_mm, stretch[k].first, stretch[k].second);
      }
      bound(n);
    }
    // No slower junction: where the corrected path bends at a node more than the original
    // allowed at the speed it passed there, the look-ahead would slow the feed (or stop) and
    // the changed timing would change the very errors corrected (seed-3 truth machine, S-path:
    // the start from rest stalled at 3 mm/s for 0.15 s, ND MAX 92.9 % cut, every later step
    // worse). There the node goes halfway to the line between its neighbours' corrections: its
    // bend halves, the neighbours' grow a little and are taken in the next round if need be.
    // (Averaging it with its neighbours instead did not converge next to a stop.)
    std::optional<pred::FeedCuts> cuts;
    for (int round = 0; round < kJunctionRounds; ++round) {
      const std::vector<std::size_t> slowed = slowed_junctions(cuts);
      if (slowed.empty()) break;
      const std::vector<Node> before = nodes;
      for (const std::size_t k : slowed) {
        if (k == 0 || k + 1 >= nodes.size()) continue;
        const Node &a = before[k - 1], &b = before[k + 1];
        Node& n = nodes[k];
        if (a.place.run != n.place.run || b.place.run != n.place.run || b.place.s <= a.place.s) continue;
        const double w = (n.place.s - a.place.s) / (b.place.s - a.place.s);
        n.correction = 0.5 * (n.correction + a.correction + w * (b.correction - a.correction));
        n.turn = 0.5 * (n.turn + a.turn + w * (b.turn - a.turn));
        bound(n);
      }
    }
  }
  out.edit = corrected_words(program, out.toolpath, tp, best, writable);
  for (const Node& n : best) out.points += n.pinned ? 0 : 1;
  if (out.best == 0 && out.iterations.size() > 1) {
    // Why: the measure that held back the prediction the objective liked best.
    std::size_t k = 1;
    for (std::size_t i = 2; i < out.iterations.size(); ++i) {
      if (objective_of(options.objective, out.iterations[i], out.iterations[0]) <
          objective_of(options.objective, out.iterations[k], out.iterations[0])) {
        k = i;
      }
    }
    const Iteration& it = out.iterations[k];
    out.unchanged = it.worse.empty() ? fmt::format("no correction lowered the objective (best: iteration {})", k)
                                     : fmt::format("every correction is worse in some measure (iteration {}: {})", k,
                                                   it.not_predicted.empty() ? it.worse : "not predicted");
    out.points = 0;
  }
  return out;
}

int corrected_decimals(const nc::Toolpath& tp) {
  const bool inch = std::any_of(tp.moves.begin(), tp.moves.end(), [](const nc::Move& mv) { return (mv.flags & nc::kInch) != 0; });
  return inch ? 5 : 4;
}

std::string corrected_text(const nc::Program& program, const Compensation& c, std::vector<std::string> header) {
  emit::EmitOptions o;
  o.header = std::move(header);
  o.min_decimals = corrected_decimals(c.toolpath);
  return emit::emit(program, c.edit, o);
}

}  // namespace ndcomp::comp
