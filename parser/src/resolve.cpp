// The resolver's run: the program's structure, the execute loop, one block, its motion and the
// moves it makes (resolver.hpp: the class and where each phase is).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <utility>

#include "ndcomp/core/memory.hpp"
#include "ndcomp/core/options.hpp"
#include "ndcomp/parser/geometry.hpp"
#include "resolver.hpp"

namespace ndcomp::nc {
namespace detail {

Resolver::Resolver(const Program& p, const ResolveOptions& o) : o_(o), d_(p.file, o.max_errors) {
  work_offsets_.resize(7);
  modal_.retract_to_r = o.g99_at_start;
  add_source(p, nullptr);
  p_ = &p;
  macro_b_ = std::any_of(p.controls.begin(), p.controls.end(), [](const Control& c) { return c.macro; });
  set_named("_value", 0);  // read before any call: 0, as LinuxCNC
  set_named("_value_returned", 0);
}

ResolveResult Resolver::run() {
  index_programs();
  reserve_huge(tp_.moves, p_->blocks.size());
  if (o_.straight_code) runs_.assign(p_->blocks.size(), 0);
  if (!d_.has_errors()) execute();  // a broken program structure is not run
  ResolveResult r;
  if (o_.straight_code) r.straight_code = finish_straight_code();
  r.toolpath = std::move(tp_);
  r.diagnostics = d_.items();
  return r;
}

void Resolver::add_source(const Program& program, std::unique_ptr<Program> owned) {
  Source s;
  s.program = &program;
  s.links = detail::link_controls(program, d_);
  for (const std::string& name : program.names) s.name_ids.push_back(named_id(name));
  s.owned = std::move(owned);
  sources_.push_back(std::move(s));
}

std::uint32_t Resolver::named_id(const std::string& name) {
  const auto [it, added] = named_ids_.try_emplace(name, static_cast<std::uint32_t>(named_.size()));
  if (added) {
    named_.push_back(0);
    named_set_.push_back(false);
    named_kind_.push_back(predefined_kind(name));
  }
  return it->second;
}

void Resolver::index_programs() {
  bool content = false;
  for (std::uint32_t i = 0; i < p_->blocks.size(); ++i) {
    const Block& b = p_->blocks[i];
    if (b.flags & kTrailer) break;
    if (b.flags & kProgramLabel) {
      const Word& w = *p_->begin_words(b);
      if (!(w.value >= 0 && w.value <= kMaxProgramNumber) || w.value != std::floor(w.value)) {
        error(p_->location(b, w.offset), fmt::format("program number {} is not a whole number "
                                                     "from 0 to {}",
                                                     w.value, kMaxProgramNumber));
        continue;
      }
      const int number = static_cast<int>(w.value);
      if (!content && !main_label_) {
        main_label_ = i;
      } else if (auto it = labels_.find(number); it != labels_.end()) {
        warning(p_->location(b, w.offset),
                fmt::format("program {} defined again (first at line {}): M98 P{} runs the first, as LinuxCNC", number,
                            p_->blocks[it->second].line, number));
      } else {
        labels_.emplace(number, i);
      }
      if (b.word_count > 1) {
        error(p_->location(b, p_->begin_words(b)[1].offset),
              "a program number line holds only the number and comments");
      }
      content = true;
      continue;
    }
    if (b.word_count > 0) content = true;
  }
}

void Resolver::execute() {
  while (!d_.saturated()) {
    const auto n = static_cast<std::uint32_t>(p_->blocks.size());
    if (pc_ >= n || (p_->blocks[pc_].flags & kTrailer)) {
      if (!stack_.empty()) {
        const CallFrame& f = stack_.back();
        error({pc_ < n ? p_->blocks[pc_].line : p_->blocks.back().line, 0},
              f.oword ? fmt::format("{} ends without its endsub", control_name(f.sub_source, f.sub_control))
                      : fmt::format("subprogram {} ends without M99", f.program));
      }
      return;  // a tape or file end without M30 is accepted, as LinuxCNC does with '%'
    }
    const Block& b = p_->blocks[pc_];
    if (b.flags & kProgramLabel) {
      if (src_ == 0 && main_label_ && pc_ == *main_label_) {
        if (o_.straight_code) (straight_.text += p_->text(b)) += '\n';
        ++pc_;
        continue;
      }
      const int number = static_cast<int>(p_->begin_words(b)->value);
      warning({b.line, 1},
              fmt::format("{} runs into program {} without {}: LinuxCNC runs on through it",
                          stack_.empty() ? "the main program" : fmt::format("subprogram {}", stack_.back().program),
                          number, stack_.empty() ? "M30/M02" : "M99"));
      ++pc_;
      continue;
    }
    if (o_.progress && tp_.executed_blocks % 65536 == 0) o_.progress(pc_, n);
    // An expansion that does not end is told at the call that repeats it, or the block.
    const std::uint32_t expanding = stack_.empty() ? b.line : main().blocks[stack_.front().return_block - 1].line;
    if (++tp_.executed_blocks > o_.max_executed_blocks) {
      d_.error(main().file, {expanding, 1},
               fmt::format("more than {} blocks executed: an endless loop or subprogram recursion?",
                           o_.max_executed_blocks));
      return;
    }
    if ((b.flags & kBlockDelete) && o_.block_delete) {
      ++pc_;
      continue;
    }
    Flow flow = Flow::kNext;
    try {
      if (b.flags & kControl) {
        ++straight_.control_runs;
        run_control(p_->controls[links().of_block[pc_]]);
        continue;
      }
      if (const Word* g65 = macro_call_word(b)) {
        ++straight_.control_runs;
        call_macro(b, *g65);
        continue;
      }
      flow = execute_block(b);
      if (o_.straight_code) write_straight(b, flow);
    } catch (const BlockError& e) {
      const std::size_t errors = d_.error_count();
      error(p_->location(b, e.offset), e.message);
      // Where a control line fails the flow is unknown; an error told before is a loop
      // running into it again: nothing more to learn.
      if ((b.flags & kControl) || d_.error_count() == errors) return;
    } catch (const TooManyMoves&) {
      d_.error(main().file, {expanding, 1},
               fmt::format("the program expands to more than {} moves (loops, subprogram repeats or "
                           "canned-cycle pecks{}); --max-moves raises the bound",
                           o_.max_moves,
                           stack_.empty() ? ""
                           : src_ == 0    ? fmt::format("; reached at line {}", b.line)
                                          : fmt::format("; reached at {}:{}", p_->file, b.line)));
      return;
    }
    switch (flow) {
      case Flow::kNext:
        ++pc_;
        break;
      case Flow::kEnd:
        return;
      case Flow::kCall: {
        if (call_count_ <= 0) {
          ++pc_;
          break;
        }
        const std::optional<std::uint32_t> start = program_start(call_program_);
        if (!start) {
          error(p_->location(b, call_offset_), no_program("M98", call_program_));
          ++pc_;
          break;
        }
        if (static_cast<int>(stack_.size()) >= o_.max_subprogram_depth) {
          error(p_->location(b, call_offset_), fmt::format("M98 P{}: subprograms nested deeper than {} (recursion?)",
                                                           call_program_, o_.max_subprogram_depth));
          return;
        }
        CallFrame f;
        f.return_block = pc_ + 1;
        f.start_block = *start;
        f.remaining = call_count_;
        f.program = call_program_;
        stack_.push_back(std::move(f));
        pc_ = *start;
        break;
      }
      case Flow::kReturn: {
        // M99 P: on at the block numbered N P of the caller's program (from its block `from`).
        auto numbered = [&](std::uint32_t from) -> std::optional<std::uint32_t> {
          try {
            return numbered_block(return_to_->first, from, return_to_->second,
                                  fmt::format("M99 P{}", return_to_->first));
          } catch (const BlockError& e) {
            error(p_->location(b, e.offset), e.message);
            return std::nullopt;
          }
        };
        if (stack_.empty() && return_to_) {  // the main program goes on there (Fanuc)
          const auto target = numbered(pc_);
          if (!target) return;
          pc_ = *target;
          break;
        }
        if (stack_.empty()) {
          warning(p_->location(b, b.offset),
                  "M99 in the main program: taken as its end (a controller would "
                  "restart it)");
          return;
        }
        if (stack_.back().oword) {
          error(p_->location(b, b.offset),
                fmt::format("M99 inside {}: an o-word subroutine returns with endsub or return",
                            control_name(stack_.back().sub_source, stack_.back().sub_control)));
          return;
        }
        if (--stack_.back().remaining > 0) {
          pc_ = stack_.back().start_block;
          if (stack_.back().macro) set_macro_locals(stack_.back().arguments);
        } else {
          pc_ = stack_.back().return_block;
          if (stack_.back().macro) restore_locals(stack_.back().caller_locals);
          stack_.pop_back();
          if (return_to_) {
            const auto target = numbered(pc_ - 1);
            if (!target) return;
            pc_ = *target;
          }
        }
        break;
      }
    }
  }
}

void Resolver::gather(const Block& b) {
  w_.clear();
  straight_words_.clear();
  straight_literal_ = true;
  for (const Word* w = p_->begin_words(b); w != p_->end_words(b); ++w) {
    if (w->letter == '#') {
      straight_literal_ = false;
      const Assignment& a = p_->assignments[w->expr()];
      // A named parameter exists (as 0) once its assignment is read: `#<n> = [#<n> + 1]`
      // counts from 0, as LinuxCNC reads it.
      if (const ExprNode& t = p_->exprs[a.target]; t.op == ExprOp::kNamed) {
        const std::uint32_t id = named_of(t);
        if (!named_set_[id] && !predefined_value(named_kind_[id])) named_[id] = 0, named_set_[id] = true;
      }
      w_.assignments.emplace_back(a.target, quoted(a.value, w->offset).value_or(kVacant));
      continue;
    }
    if (!w->is_literal() && vacant(w->expr())) {  // Fanuc: a vacant value drops its word
      straight_literal_ = false;
      continue;
    }
    const double v = w->is_literal() ? w->value : eval(w->expr());
    if (o_.straight_code) record_straight(*w, v);
    if (!std::isfinite(v)) {
      throw BlockError{w->offset, fmt::format("word {} has the non-finite value {}", w->letter, v)};
    }
    if (w->letter == 'G' || w->letter == 'M') {
      const double scaled = w->letter == 'G' ? v * 10 : v;
      const double r = std::round(scaled);
      if (std::fabs(scaled - r) > 1e-6 || r < 0 || r > 99999) {
        throw BlockError{w->offset, fmt::format("{}{} is not a valid {} code", w->letter, v, w->letter)};
      }
      (w->letter == 'G' ? w_.g : w_.m).push_back({static_cast<int>(r), w->offset});
      continue;
    }
    if (w->letter == 'O') continue;
    const int i = letter_index(w->letter);
    if (w_.present & (1u << i)) {
      throw BlockError{w->offset, fmt::format("word {} appears twice in the block (first at "
                                              "column {})",
                                              w->letter, w_.offset[i] - b.offset + 1)};
    }
    w_.present |= 1u << i;
    w_.value[i] = v;
    w_.offset[i] = w->offset;
    w_.has_point[i] = w->has_point();
  }
}

void Resolver::reject_letters() {
  for (char c : {'U', 'V', 'W'}) {
    if (w_.has(c)) {
      throw BlockError{w_.at(c), fmt::format("{} axis words are not supported (ndcomp "
                                             "machines have X Y Z A B C)",
                                             c)};
    }
  }
  for (char c : {'E'}) {
    if (w_.has(c)) throw BlockError{w_.at(c), fmt::format("{} words are not supported", c)};
  }
}

Resolver::Flow Resolver::execute_block(const Block& b) {
  gather(b);
  reject_letters();
  // Modal groups: at most one G code of each group per block.
  std::array<std::optional<Located>, detail::kModalGroups> by_group{};
  std::vector<Located> non_modal;
  for (const Located& g : w_.g) {
    const detail::GCode* info = detail::find_g_code(g.code);
    if (!info) throw BlockError{g.offset, fmt::format("{} is not a G code of this dialect", g_name(g.code))};
    if (!info->group) throw BlockError{g.offset, fmt::format("{}: {}", g_name(g.code), info->text)};
    if (*info->group == ModalGroup::kNonModal) {
      for (const Located& other : non_modal) {
        throw BlockError{g.offset, fmt::format("{} and {} are both non-modal codes of group 0 "
                                               "in one block",
                                               g_name(other.code), g_name(g.code))};
      }
      non_modal.push_back(g);
      continue;
    }
    auto& slot = by_group[static_cast<int>(*info->group)];
    if (slot) {
      throw BlockError{g.offset,
                       fmt::format("{} and {} are in the same modal group", g_name(slot->code), g_name(g.code))};
    }
    slot = g;
  }
  std::array<std::optional<Located>, detail::kMGroups> m_by_group{};
  for (const Located& m : w_.m) {
    const MGroup group = classify_m(m.code);
    if (group == MGroup::kOther || group == MGroup::kMachineFunction) continue;
    auto& slot = m_by_group[static_cast<int>(group)];
    if (slot && !(group == MGroup::kCoolant && slot->code != 9 && m.code != 9)) {
      throw BlockError{m.offset, fmt::format("M{} and M{} are in the same modal group", slot->code, m.code)};
    }
    slot = m;
  }
  auto group = [&](ModalGroup g) -> const std::optional<Located>& { return by_group[static_cast<int>(g)]; };
  auto m_group = [&](MGroup g) -> const std::optional<Located>& { return m_by_group[static_cast<int>(g)]; };
  used_ = 0;
  use('N');
  apply_assignments(b);

  // The standard's order of execution: feed mode, then F, then units (so `G20 F6` is 6 mm/min
  // after G21, as LinuxCNC runs it); the axis words are read in the block's units.
  if (const auto& g = group(ModalGroup::kFeedMode)) {
    const FeedMode mode = g->code == 930   ? FeedMode::kInverseTime
                          : g->code == 950 ? FeedMode::kPerRevolution
                                           : FeedMode::kPerMinute;
    if (mode != modal_.feed_mode)
      modal_.feed = modal_.angular_feed = 0;  // a feed of another mode means nothing in this one
    modal_.feed_mode = mode;
  }
  if (w_.has('F')) {
    use('F');
    const double f = w_['F'];
    if (f < 0) throw BlockError{w_.at('F'), fmt::format("negative feed F{}", f)};
    modal_.feed = modal_.feed_mode == FeedMode::kInverseTime ? f / units::kSecondsPerMinute
                  : modal_.feed_mode == FeedMode::kPerMinute ? f * unit_scale() / units::kSecondsPerMinute
                                                             : f * unit_scale();
    modal_.angular_feed = f / units::kSecondsPerMinute;  // deg/s, for moves of rotary axes only
  }
  if (const auto& g = group(ModalGroup::kUnits)) modal_.inch = g->code == 200;
  if (w_.has('S')) use('S');
  if (w_.has('T')) {
    use('T');
    next_tool_ = static_cast<int>(whole('T', 0, 99999, "tool number"));
    if (next_tool_ != 0) tool_length(next_tool_, w_.at('T'));  // LinuxCNC: "Requested tool 5 not found"
  }
  bool stops = false;
  if (const auto& m = m_group(MGroup::kSpindle); m && m->code != 19) spindle_ = m->code;
  if (m_group(MGroup::kToolChange)) {
    tool_ = next_tool_;
    spindle_tool_mm_ =
        o_.tool_table.empty() || tool_ == 0 ? std::numeric_limits<double>::quiet_NaN() : tool_length(tool_, 0);
    stops = true;
  }
  for (const Located& m : w_.m) {
    if (classify_m(m.code) != MGroup::kSubprogram) stops = true;  // waits for completion
    if (classify_m(m.code) == MGroup::kMachineFunction) {
      for (char c : {'P', 'Q', 'L'}) use(c);  // LinuxCNC's outputs and waits (M62-M68) take them
    }
    if (m.code == 19) use('R'), use('Q'), use('P');  // spindle orientation: angle, direction, wait
    if (classify_m(m.code) != MGroup::kOther) continue;
    if (const KinematicCode* k = kinematic_code(m.code)) {
      modal_.kinematics_rtcp = k->rtcp;
    } else {
      warning(p_->location(b, m.offset),
              fmt::format("M{} is not a code of this dialect: taken as a machine function that stops "
                          "the motion, the kinematic mode unchanged (a machine file's [dialect] table "
                          "maps RTCP codes)",
                          m.code));
    }
  }

  if (non_modal.size() == 1 && (non_modal[0].code == 40)) {
    use('P');
    if (!w_.has('P')) throw BlockError{non_modal[0].offset, "G04 needs the dwell time P [s]"};
    const double t = w_['P'];
    if (t < 0) throw BlockError{w_.at('P'), fmt::format("negative dwell time P{}", t)};
    push_dwell(b, t);
  }
  if (const auto& g = group(ModalGroup::kPlane)) {
    modal_.plane = g->code == 170 ? Plane::kXY : g->code == 180 ? Plane::kZX : Plane::kYZ;
  }
  if (const auto& g = group(ModalGroup::kToolLength)) {
    double offset = 0;  // G49
    if (g->code == 490) {
      modal_.tool_length = ToolLength::kOff;
      length_offset_ = 0;
    } else {
      modal_.tool_length = g->code == 434 ? ToolLength::kRtcp : ToolLength::kLength;
      use('H');
      length_offset_ = w_.has('H') ? static_cast<int>(whole('H', 0, 99999, "length offset")) : tool_;
      const int tool = length_offset_ != 0 ? length_offset_ : tool_;  // H0: the tool in the spindle (LinuxCNC)
      offset = tool == 0 ? 0.0 : o_.tool_offset_sign * tool_length(tool, g->offset);
    }
    // The tool stays where it is, so the program's Z moves by the change; not where the block
    // also changes the tool (M6): LinuxCNC then reads the position back as it was.
    if (!m_group(MGroup::kToolChange)) pos_[kZ] -= offset - tool_offset_z_;
    tool_offset_z_ = offset;
  }
  if (const auto& g = group(ModalGroup::kWorkOffset)) {
    // G54 -> 1 ... G59 -> 6; G59.1-G59.3 -> 7-9, LinuxCNC's G10 L2 P7-P9 (where Fanuc's G54.1 P1-P3 are)
    int index = g->code % 10 != 0 && g->code != 541 ? 6 + g->code % 10 : g->code / 10 - 53;
    if (g->code == 541) {
      use('P');
      if (!w_.has('P')) throw BlockError{g->offset, "G54.1 needs P1, P2, ... (the additional work offset)"};
      index = 6 + static_cast<int>(whole('P', 1, 300, "additional work offset"));
    }
    select_work_offset(index);
  }
  if (const auto& g = group(ModalGroup::kPathControl)) {
    modal_.exact_stop = g->code != 640;  // G61 exact path and G61.1 exact stop both stop at each end
    if (g->code == 640) use('P'), use('Q');
  }
  if (group(ModalGroup::kLookAhead)) use('P'), use('Q');  // G05.1 Q1 / G08 P1: on or off
  if (const auto& g = group(ModalGroup::kDistance)) modal_.incremental = g->code == 910;
  if (const auto& g = group(ModalGroup::kArcDistance)) modal_.absolute_ijk = g->code == 901;
  if (const auto& g = group(ModalGroup::kMotion)) {
    if (const auto& c = group(ModalGroup::kCannedCycle); c && c->code != 800) {
      throw BlockError{c->offset, fmt::format("{} and {} in one block: a motion code cancels "
                                              "the cycle",
                                              g_name(g->code), g_name(c->code))};
    }
    modal_.motion = g->code;
    cancel_cycle();
  }
  if (const auto& g = group(ModalGroup::kCannedCycle)) {
    if (g->code == 800) {
      cancel_cycle();
    } else {
      // Another cycle needs its own R, bottom and Q (LinuxCNC); the run's start height stays.
      if (modal_.cycle != 0 && modal_.cycle != g->code) cycle_r_.reset(), cycle_bottom_.reset(), cycle_q_.reset();
      modal_.cycle = g->code;
    }
  }
  if (const auto& g = group(ModalGroup::kReturnMode)) modal_.retract_to_r = g->code == 990;

  const bool axes = (w_.present & axis_mask()) != 0;
  const bool g53 = !non_modal.empty() && non_modal[0].code == 530;
  bool axes_consumed = false;
  if (!non_modal.empty() && !g53 && non_modal[0].code != 40 && non_modal[0].code != 90) {
    const Located& g = non_modal[0];
    if (axes && group(ModalGroup::kMotion)) {
      throw BlockError{g.offset, fmt::format("{} and {} both use the axis words of the block", g_name(g.code),
                                             g_name(group(ModalGroup::kMotion)->code))};
    }
    axes_consumed = true;
    non_modal_axes(b, g);
  }
  if (axes && !axes_consumed) {
    if (modal_.cycle != 0 && !g53)
      canned_cycle(b);
    else
      motion(b, g53);
  } else if (!axes_consumed && full_circle()) {
    motion(b, false);
  } else if (g53) {
    throw BlockError{non_modal[0].offset, "G53 needs axis words"};
  } else if (!axes_consumed && modal_.cycle == 0 && group(ModalGroup::kMotion) &&
             (modal_.motion == 0 || modal_.motion == 10)) {
    motion(b, false);  // `G0` or `G1` alone: a move of length 0, as LinuxCNC makes it
  }
  if (stops && !tp_.moves.empty()) tp_.moves.back().flags |= kStopAfter;

  for (char c : {'I', 'J', 'K', 'R'}) {
    if (w_.has(c) && !(used_ & (1u << letter_index(c)))) {
      throw BlockError{w_.at(c), fmt::format("{} word with no G02/G03 to use it", c)};
    }
  }
  Flow flow = Flow::kNext;
  if (const auto& m = m_group(MGroup::kStop); m && (m->code == 2 || m->code == 30)) {
    flow = Flow::kEnd;
  }
  if (const auto& m = m_group(MGroup::kSubprogram)) {
    if (m->code == 98) {
      use('P'), use('L');
      if (!w_.has('P')) throw BlockError{m->offset, "M98 needs P, the program number"};
      call_program_ = static_cast<int>(whole('P', 0, kMaxProgramNumber, "program number"));
      call_count_ = w_.has('L') ? whole('L', 0, 99999999, "repeat count") : 1;
      call_offset_ = m->offset;
      flow = Flow::kCall;
    } else {
      return_to_.reset();
      if (w_.has('P')) {  // return to the block numbered N P of the caller (Fanuc)
        use('P');
        return_to_ = {static_cast<std::uint32_t>(whole('P', 0, 99999, "sequence number")), w_.at('P')};
      }
      flow = Flow::kReturn;
    }
  }
  for (char c : {'P', 'Q', 'L', 'D', 'H'}) {
    if (w_.has(c) && !(used_ & (1u << letter_index(c)))) {
      warning(p_->location(b, w_.at(c)), fmt::format("{} word has no effect in this block", c));
    }
  }
  return flow;
}

void Resolver::non_modal_axes(const Block& b, const Located& g) {
  AxisVector given{};
  std::array<bool, kAxisCount> named{};
  bool any = false;
  for (int i = 0; i < kAxisCount; ++i) {
    if (w_.has(kAxisLetters[i])) {
      named[i] = any = true;
      given[i] = axis_word(i);
      tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << i));
    }
  }
  switch (g.code) {
    case 280:
    case 300: {
      const AxisVector home = g.code == 280 ? home_ : home30_;
      AxisVector via = pos_;
      for (int i = 0; i < kAxisCount; ++i) {
        if (named[i]) via[i] = modal_.incremental ? pos_[i] + given[i] : given[i];
      }
      push_rapid(b, via);  // without axis words a move of length 0, as LinuxCNC makes it
      AxisVector target = via;
      const AxisVector o = origin();
      for (int i = 0; i < kAxisCount; ++i) {
        if (named[i] || !any) target[i] = home[i] - o[i] - (i == kZ ? tool_offset_z_ : 0.0);
      }
      push_rapid(b, target);
      return;
    }
    case 100: {
      use('L'), use('P');
      if (!w_.has('L') || !w_.has('P')) throw BlockError{g.offset, "G10 needs L2 or L20 and P"};
      const int l = static_cast<int>(whole('L', 0, 99, "G10 L"));
      int n = static_cast<int>(whole('P', 0, 6 + 300, "work offset"));
      if (n == 0) n = work_offset_;
      if (n < 1 || n > 6 + 300) throw BlockError{w_.at('P'), fmt::format("G10 P{}: no such work offset", n)};
      if (l != 2 && l != 20) throw BlockError{w_.at('L'), fmt::format("G10 L{} is not supported (only L2 and L20)", l)};
      use('R');
      if (w_.has('R') && w_['R'] != 0) {
        throw BlockError{w_.at('R'), fmt::format("G10 R{}: rotated work offsets are not supported", w_['R'])};
      }
      if (static_cast<std::size_t>(n) >= work_offsets_.size()) work_offsets_.resize(n + 1);
      const AxisVector machine = to_machine(pos_);
      for (int i = 0; i < kAxisCount; ++i) {
        if (!named[i]) continue;
        work_offsets_[n][i] = l == 2 ? given[i] : machine[i] - g92_[i] - given[i];
      }
      if (n == work_offset_) reframe(machine);
      return;
    }
    case 520: {  // a local offset from the work offset, shared with G92 (as LinuxCNC)
      const AxisVector machine = to_machine(pos_);
      for (int i = 0; i < kAxisCount; ++i) {
        if (named[i]) g92_[i] = given[i];
      }
      reframe(machine);
      return;
    }
    case 920: {
      if (!any) throw BlockError{g.offset, "G92 needs axis words"};
      const AxisVector machine = to_machine(pos_);
      for (int i = 0; i < kAxisCount; ++i) {
        if (named[i]) g92_[i] = machine[i] - work_offsets_[work_offset_][i] - given[i];
      }
      reframe(machine);
      return;
    }
    default: {  // G92.1 G92.2 G92.3 take no axis words
      if (any) throw BlockError{first_axis_offset(), fmt::format("{} takes no axis words", g_name(g.code))};
      const AxisVector machine = to_machine(pos_);
      if (g.code == 921) g92_saved_ = g92_ = AxisVector{};
      if (g.code == 922) g92_saved_ = std::exchange(g92_, AxisVector{});
      if (g.code == 923) g92_ = g92_saved_;
      reframe(machine);
      return;
    }
  }
}

bool Resolver::full_circle() const {
  if ((modal_.motion != 20 && modal_.motion != 30) || modal_.cycle != 0) return false;
  const PlaneAxes pa = plane_axes(modal_.plane);
  return w_.has("IJK"[pa.first]) || w_.has("IJK"[pa.second]);
}

bool Resolver::rotary_only(const AxisVector& from, const AxisVector& to) {
  bool turns = false;
  for (int i = 0; i < kAxisCount; ++i) {
    if (from[i] == to[i]) continue;
    if (!is_rotary(i)) return false;
    turns = true;
  }
  return turns;
}

void Resolver::motion(const Block& b, bool g53) {
  AxisVector target = pos_;
  const AxisVector o = origin();
  if (g53 && modal_.incremental) throw BlockError{g_offset(530), "G53 in incremental mode G91"};
  for (int i = 0; i < kAxisCount; ++i) {
    if (!w_.has(kAxisLetters[i])) continue;
    tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << i));
    const double v = axis_word(i);
    target[i] = g53 ? v - o[i] - (i == kZ ? tool_offset_z_ : 0.0) : modal_.incremental ? pos_[i] + v : v;
  }
  if (const auto xy = polar_xy(pos_)) {
    if (g53) throw BlockError{g_offset(530), "G53 with polar words @ ^"};
    std::tie(target[kX], target[kY]) = *xy;
    tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << kX) | (1u << kY));
  }
  if (g53 && modal_.motion != 0 && modal_.motion != 10) {
    throw BlockError{g_offset(530), "G53 works with G00 or G01 only"};
  }
  const bool feed_move = modal_.motion != 0;
  if (feed_move) {
    if (modal_.feed_mode == FeedMode::kInverseTime && !w_.has('F')) {
      throw BlockError{motion_offset(), fmt::format("{} under G93 inverse time needs F in "
                                                    "the block",
                                                    g_name(modal_.motion))};
    }
    if (modal_.feed <= 0) {
      throw BlockError{motion_offset(), fmt::format("{} with no feed rate: program F", g_name(modal_.motion))};
    }
  }
  Move mv = base_move(b, modal_.motion == 0    ? MoveKind::kRapid
                         : modal_.motion == 10 ? MoveKind::kLinear
                         : modal_.motion == 20 ? MoveKind::kArcCw
                                               : MoveKind::kArcCcw);
  mv.end = target;
  if (feed_move && modal_.feed_mode == FeedMode::kPerMinute && rotary_only(pos_, target)) {
    mv.feed = modal_.angular_feed;  // G94 F is deg/min where only rotary axes move, in G20 too
  }
  if (g53) mv.flags |= kMachineCoords;
  if (g_offset(90) != kNone) mv.flags |= kExactStop;
  if (modal_.motion == 20 || modal_.motion == 30) {
    mv.arc = static_cast<std::uint32_t>(tp_.arcs.size());
    tp_.arcs.push_back(arc(target));
  }
  append(mv);
  pos_ = target;
}

std::uint32_t Resolver::g_offset(int code10) const {
  for (const Located& g : w_.g) {
    if (g.code == code10) return g.offset;
  }
  return kNone;
}

std::uint32_t Resolver::motion_offset() const {
  for (int code : {20, 30, 10, 0}) {
    if (g_offset(code) != kNone) return g_offset(code);
  }
  return first_axis_offset();
}

long long Resolver::whole(char c, long long lo, long long hi, const char* what) const {
  const double v = w_[c];
  if (!(v >= static_cast<double>(lo) && v <= static_cast<double>(hi)) || v != std::floor(v)) {
    throw BlockError{w_.at(c),
                     fmt::format("{}{} is not a valid {} (a whole number from {} to {})", c, v, what, lo, hi)};
  }
  return static_cast<long long>(v);
}

double Resolver::axis_word(int i) const {
  const char c = kAxisLetters[i];
  const double v = w_[c];
  if (is_rotary(i)) {
    const double deg = w_.has_point[letter_index(c)] ? v : v * o_.integer_unit;
    return units::deg_to_rad(deg);  // rotary words are degrees, never inch-scaled
  }
  return linear_word(c);
}

std::uint32_t Resolver::axis_mask() const {
  std::uint32_t m = (1u << letter_index('@')) | (1u << letter_index('^'));
  for (char c : kAxisLetters) m |= 1u << letter_index(c);
  return m;
}

std::optional<std::pair<double, double>> Resolver::polar_xy(const AxisVector& from) const {
  if (!w_.has('@') && !w_.has('^')) return std::nullopt;
  const char word = w_.has('@') ? '@' : '^';
  if (w_.has('X') || w_.has('Y')) {
    throw BlockError{w_.at(word), "polar words @ ^ and X or Y in one block"};
  }
  if (modal_.plane != Plane::kXY)
    throw BlockError{w_.at(word), fmt::format("polar words @ ^ in {}: only in G17", plane_name(modal_.plane))};
  const double r0 = std::hypot(from[kX], from[kY]), a0 = std::atan2(from[kY], from[kX]);
  const double r = w_.has('@') ? linear_word('@') + (modal_.incremental ? r0 : 0.0) : r0;
  const double a = w_.has('^') ? units::deg_to_rad(w_['^']) + (modal_.incremental ? a0 : 0.0) : a0;
  return std::pair{r * std::cos(a), r * std::sin(a)};
}

std::uint32_t Resolver::first_axis_offset() const {
  for (char c : kAxisLetters) {
    if (w_.has(c)) return w_.at(c);
  }
  return w_.g.empty() ? 0 : w_.g.front().offset;
}

Move Resolver::base_move(const Block& b, MoveKind kind) {
  Move mv;
  mv.kind = kind;
  // A move of a subroutine file belongs to the program's block that called into it.
  mv.block = src_ == 0 ? static_cast<std::uint32_t>(&b - p_->blocks.data()) : attribution_block_;
  mv.plane = modal_.plane;
  mv.feed_mode = modal_.feed_mode;
  mv.feed = kind == MoveKind::kRapid ? 0.0 : modal_.feed;
  mv.tool_length = modal_.kinematics_rtcp ? ToolLength::kRtcp : modal_.tool_length;
  mv.frame = current_frame();
  if (tp_.moves.empty()) tp_.start = pos_;
  if (modal_.exact_stop) mv.flags |= kExactStop;
  if (modal_.inch) mv.flags |= kInch;
  if (modal_.incremental) mv.flags |= kIncremental;
  return mv;
}

void Resolver::push_move(const Block& b, MoveKind kind, const AxisVector& target) {
  Move mv = base_move(b, kind);
  mv.end = target;
  append(mv);
  pos_ = target;
}

void Resolver::push_dwell(const Block& b, double seconds) {
  Move mv = base_move(b, MoveKind::kDwell);
  mv.end = pos_;
  mv.feed = seconds;
  append(mv);
}

std::optional<double> cycle_r_, cycle_bottom_, cycle_q_, cycle_dwell_s_;  // [mm], [s]
std::optional<double> cycle_start_height_;                                // [mm] before the run of cycles

const KinematicCode* Resolver::kinematic_code(int m) const {
  const KinematicCode* found = nullptr;
  for (const KinematicCode& k : o_.kinematic_codes) found = k.m == m ? &k : found;
  return found;
}

}  // namespace detail

bool ResolveResult::ok() const {
  return std::none_of(diagnostics.begin(), diagnostics.end(),
                      [](const Diagnostic& d) { return d.severity == Severity::kError; });
}

ResolveResult resolve(const Program& program, const ResolveOptions& options) {
  require_valid(options, "ResolveOptions");
  return detail::Resolver(program, options).run();
}

std::optional<std::string> ResolveOptions::invalid() const {
  if (!(integer_unit > 0)) return out_of_range("integer_unit", integer_unit, "> 0");
  if (tool_offset_sign != 1 && tool_offset_sign != -1)
    return out_of_range("tool_offset_sign", tool_offset_sign, "1 or -1");
  if (!(arc_radius_tolerance_mm > 0)) return out_of_range("arc_radius_tolerance_mm", arc_radius_tolerance_mm, "> 0");
  if (!(arc_radius_tolerance_inch > 0)) {
    return out_of_range("arc_radius_tolerance_inch", arc_radius_tolerance_inch, "> 0");
  }
  if (!(arc_radius_tolerance_rel >= 0))
    return out_of_range("arc_radius_tolerance_rel", arc_radius_tolerance_rel, ">= 0");
  if (max_subprogram_depth < 1) return out_of_range("max_subprogram_depth", max_subprogram_depth, ">= 1");
  if (max_oword_depth < 1) return out_of_range("max_oword_depth", max_oword_depth, ">= 1");
  if (max_executed_blocks < 1) {
    return out_of_range("max_executed_blocks", static_cast<double>(max_executed_blocks), ">= 1");
  }
  if (max_moves < 1) return out_of_range("max_moves", static_cast<double>(max_moves), ">= 1");
  if (max_errors < 1) return out_of_range("max_errors", static_cast<double>(max_errors), ">= 1");
  return std::nullopt;
}

}  // namespace ndcomp::nc
