#include "node.hpp"

#include <algorithm>

#include "ndcomp/emitter/emitter.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/predictor/interpolator.hpp"

namespace ndcomp::comp {
namespace {

constexpr std::size_t kNoMove = static_cast<std::size_t>(-1);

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

}  // namespace

bool programmed_axis(const nc::Toolpath& tp, int a) { return (tp.axes_used >> a & 1) != 0; }

bool written_axis(const nc::Toolpath& tp, const Node& n, int a) {
  return programmed_axis(tp, a) && (a < 3 || n.fraction < 1 || !n.turn.isZero());
}

NodePlacement::NodePlacement(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                             const pred::Path& path, const pred::ProgrammedPath& programmed,
                             const est::IdealPath& ideal, bool own)
    : m_(m),
      tp_(tp),
      path_(path),
      programmed_(programmed),
      ideal_(ideal),
      places_(point_places(ideal, programmed, own)),
      writable_(emit::editable_moves(program, tp)),
      splittable_(tp.moves.size(), 0),
      segment_of_(tp.moves.size(), 0) {
  // Blocks of one move only can be split, and only those a copy of which does nothing but move.
  for (std::size_t i = 0; i < tp.moves.size(); ++i) {
    const std::uint32_t b = tp.moves[i].block;
    splittable_[i] = b > 0 && writable_[i] && emit::copy_only_moves(program, program.blocks[b]);
  }
  for (std::size_t i = 0; i < path.segments.size(); ++i) segment_of_[path.segments[i].move] = i;
}

Node NodePlacement::node_on(const pred::Segment& g, double fraction, const est::PathPosition& place) const {
  Node n;
  n.move = g.move;
  n.fraction = fraction;
  n.q = fraction >= 1 ? g.q1 : pred::axes_at(m_, g, fraction * g.length);
  n.tool_mm = g.tool_mm;
  n.pose = kin::forward(m_, n.q, n.tool_mm);
  n.place = place;
  return n;
}

std::vector<Node> NodePlacement::at_block_ends() const {
  // Only where the block makes that one move and no other: the corrected words are the block's,
  // and a block run twice (a subprogram called twice) or making several moves (a canned cycle)
  // has one text for all of them.
  std::vector<Node> nodes;
  for (std::size_t i = 0; i < path_.segments.size(); ++i) {
    const pred::Segment& g = path_.segments[i];
    const nc::Move& mv = tp_.moves[g.move];
    // Feed lines only: a rapid is never corrected (nor is the start of the feed run after it).
    if (!writable_[g.move] || g.rapid || mv.kind != nc::MoveKind::kLinear) continue;
    // Only where the words it writes can return to their programmed values after it (the
    // demo's retract before a subprogram run twice cannot).
    if (!restoring_move(tp_, writable_, g.move)) continue;
    Node n = node_on(g, 1.0, places_[programmed_.ends[i]]);
    n.pinned = g.stop_at_end;
    nodes.push_back(n);
  }
  return nodes;
}

std::vector<Node> NodePlacement::inserted_where_the_error_bends(std::vector<Node> nodes, const ErrorProfile& errors,
                                                                const CompensateOptions& options) const {
  std::vector<Node> grown;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const Node& n = nodes[k];
    const std::size_t i = segment_of_[n.move];
    const pred::Segment& g = path_.segments[i];
    // The node the move piece starts from: the one before in the same move, or the end of
    // the move before (none after an arc or a dwell: the piece starts at its programmed start).
    const Node* prev =
        k > 0 && (nodes[k - 1].move == n.move || nodes[k - 1].move + 1 == n.move) ? &nodes[k - 1] : nullptr;
    const double from = prev && prev->move == n.move ? prev->fraction : 0.0;
    const bool known_start = prev || (i > 0 && programmed_.ends[i - 1] != pred::ProgrammedPath::kNoPoint);
    const est::PathPosition start = prev ? prev->place : known_start ? places_[programmed_.ends[i - 1]] : n.place;
    // Between two stops too: there only inserted nodes can move the path (LinuxCNC's
    // xyzac_switchkins_test_2, whose every block is one: ND MAX 0.163 -> 0.161 mm without,
    // 0.081 mm with; the S-path's plunge: 97.4 % -> 98.6 % cut).
    // No inserted block shorter than the controller runs in its block time at the move's
    // fastest (a real controller slows the feed for shorter blocks).
    const double fastest = g.measure == pred::Segment::Measure::kLength ? g.limits.velocity : 0.0;
    const double spacing = std::max(options.insert_spacing_mm, m_.interpolator.block_time_s * fastest);
    if (options.insert_tolerance_mm > 0 && !g.rapid && splittable_[n.move] && known_start && start.run == n.place.run &&
        n.place.s - start.s > 2 * spacing) {
      const auto [deviation, u] = errors.bulge(n.place.run, start.s + spacing, n.place.s - spacing);
      if (deviation > options.insert_tolerance_mm) {
        const double w = (u - start.s) / (n.place.s - start.s);
        Node inserted = node_on(g, from + w * (n.fraction - from), {n.place.run, u});
        const Vec3 before = prev ? prev->correction : Vec3::Zero();
        inserted.correction = before + w * (n.correction - before);  // the corrected path as it was
        const Vec3 turned = prev ? prev->turn : Vec3::Zero();
        inserted.turn = turned + w * (n.turn - turned);
        grown.push_back(inserted);
      }
    }
    grown.push_back(n);
  }
  return grown;
}

std::vector<std::pair<double, double>> NodePlacement::stretches(const std::vector<Node>& nodes) const {
  std::vector<std::pair<double, double>> out(nodes.size());
  double lo = 0;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    if (k > 0 && nodes[k - 1].place.run != nodes[k].place.run) lo = 0;
    if (nodes[k].pinned) lo = nodes[k].place.s;
    out[k].first = lo;
  }
  double hi = 0;
  for (std::size_t k = nodes.size(); k-- > 0;) {
    if (k + 1 == nodes.size() || nodes[k + 1].place.run != nodes[k].place.run)
      hi = ideal_.run_length(nodes[k].place.run);
    if (nodes[k].pinned) hi = nodes[k].place.s;
    out[k].second = hi;
  }
  return out;
}

}  // namespace ndcomp::comp
