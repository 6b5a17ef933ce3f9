// Resolver: executes a Program's blocks as the controller would and records the Toolpath.
#include "ndcomp/parser/resolve.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <unordered_map>
#include <utility>

#include "ndcomp/core/memory.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/parser/geometry.hpp"

namespace ndcomp::nc {
namespace {

using units::kMmPerInch;

constexpr int kLetters = 26;
constexpr long long kMaxProgramNumber = 99999999;  // O / % numbers: eight digits
int letter_index(char c) { return c - 'A'; }

// Modal groups of G codes (code10 = G number x 10: G43.4 -> 434).
enum class Group {
  kNonModal,  // G04 G09 G10 G28 G30 G53 G92*
  kMotion,
  kPlane,
  kDistance,
  kArcDistance,
  kFeedMode,
  kUnits,
  kCutterComp,
  kToolLength,
  kReturnMode,
  kWorkOffset,
  kPathControl,
  kRotation,
  kSpindleMode,
  kLookAhead,
  kCannedCycle,
};

/// Classification of a G code: its group, or the reason it is refused.
struct GInfo {
  std::optional<Group> group;
  const char* refusal = nullptr;
};

GInfo classify_g(int code10) {
  switch (code10) {
    case 0: case 10: case 20: case 30: return {Group::kMotion};
    case 800: return {Group::kCannedCycle};  // Fanuc group 09: cancels a cycle, motion stays
    case 40: case 90: case 100: case 280: case 300: case 530: case 920: case 921: case 922:
    case 923: return {Group::kNonModal};
    case 170: case 180: case 190: return {Group::kPlane};
    case 200: case 210: return {Group::kUnits};
    case 400: return {Group::kCutterComp};
    case 410: case 420: return {{}, "cutter radius compensation G41/G42 is not supported; "
                                    "program the tool centre path"};
    case 430: case 434: case 490: return {Group::kToolLength};
    case 440: return {{}, "negative tool length offset G44 is not supported; use G43"};
    case 540: case 550: case 560: case 570: case 580: case 590: case 541: return {Group::kWorkOffset};
    case 610: case 640: return {Group::kPathControl};
    case 690: return {Group::kRotation};
    case 682: case 683: case 684: return {{}, "tilted working plane G68.2/G68.3/G68.4 is not "
                                              "supported; program in the work frame"};
    case 680: return {{}, "coordinate rotation G68 is not supported"};
    case 900: case 910: return {Group::kDistance};
    case 901: case 911: return {Group::kArcDistance};
    case 930: case 940: case 950: return {Group::kFeedMode};
    case 960: case 970: return {Group::kSpindleMode};
    case 980: case 990: return {Group::kReturnMode};
    case 51: case 80: return {Group::kLookAhead};  // G05.1 / G08: look-ahead, always on here
    case 50: case 52: case 53: case 60: case 62: return {{}, "spline, NURBS and high-speed "
        "cycle interpolation (G05, G05.2, G05.3, G06.x) are not supported; output G01 from CAM"};
    case 330: case 331: case 760: return {{}, "thread cutting (G33/G76) is not supported"};
    case 382: case 383: case 384: case 385: return {{}, "probing G38.x is not supported"};
    case 150: case 160: return {{}, "polar coordinates G15/G16 are not supported"};
    case 500: case 510: case 501: case 511: return {{}, "scaling and mirroring G50/G51 are not "
                                                        "supported"};
    case 70: return {{}, "G07 (lathe diameter mode / cylindrical interpolation) is not "
                         "supported"};
    case 520: return {{}, "local coordinate system G52 is not supported; use G92 or G54-G59"};
    default: break;
  }
  switch (code10) {
    case 730: case 810: case 820: case 830: case 850: case 860: case 890:
      return {Group::kCannedCycle};
    case 740: case 840: return {{}, "tapping cycles G74/G84 are not supported (spindle-synchronised "
                                    "feed); expand them in CAM"};
    case 760: case 870: case 880: return {{}, "boring cycles G76/G87/G88 are not supported; expand "
                                              "them in CAM"};
    default: break;
  }
  if (code10 >= 700 && code10 <= 760) return {{}, "lathe cycles G70-G76 are not supported"};
  return {};
}

std::string g_name(int code10) {
  return code10 % 10 ? fmt::format("G{:02d}.{}", code10 / 10, code10 % 10)
                     : fmt::format("G{:02d}", code10 / 10);
}

// M codes whose meaning ndcomp knows; every other M is a machine function that waits.
enum class MGroup { kStop, kToolChange, kSpindle, kCoolant, kOverride, kSubprogram, kOther };

/// M codes of the standard and of LinuxCNC that move nothing ndcomp predicts, but that are
/// known (feed and spindle overrides, digital and analogue outputs, waits, modal state): taken
/// as machine functions that stop the motion, without a warning.
bool known_machine_function(int m) {
  return (m >= 50 && m <= 53) || (m >= 61 && m <= 73);
}
MGroup classify_m(int m) {
  switch (m) {
    case 0: case 1: case 2: case 30: case 60: return MGroup::kStop;
    case 6: return MGroup::kToolChange;
    case 3: case 4: case 5: case 19: return MGroup::kSpindle;
    case 7: case 8: case 9: return MGroup::kCoolant;
    case 48: case 49: return MGroup::kOverride;
    case 98: case 99: return MGroup::kSubprogram;
    default: return MGroup::kOther;
  }
}

struct Located {
  int code;
  std::uint32_t offset;
};

/// The values of one block's words after evaluation.
struct BlockWords {
  std::array<double, kLetters> value{};
  std::array<std::uint32_t, kLetters> offset{};
  std::array<bool, kLetters> has_point{};  // literal written with a decimal point
  std::uint32_t present = 0;
  std::vector<Located> g;
  std::vector<Located> m;
  std::vector<std::pair<std::uint32_t, double>> assignments;  // target expr, value

  bool has(char c) const { return present & (1u << letter_index(c)); }
  double operator[](char c) const { return value[letter_index(c)]; }
  std::uint32_t at(char c) const { return offset[letter_index(c)]; }
  void clear() {
    present = 0;
    g.clear();
    m.clear();
    assignments.clear();
  }
};

/// Thrown to abandon the current block; caught per block.
struct BlockError {
  std::uint32_t offset;
  std::string message;
};

/// An arc radius beyond any machine's travel [mm].
constexpr double kLargestRadiusMm = 1e6;

/// The program's expansion reached ResolveOptions::max_moves: resolving stops.
struct TooManyMoves {};

class Resolver {
 public:
  Resolver(const Program& p, const ResolveOptions& o)
      : p_(p), o_(o), d_(p.file, o.max_errors), named_(p.names.size()),
        named_set_(p.names.size(), false) {
    work_offsets_.resize(7);
  }

  ResolveResult run() {
    index_programs();
    reserve_huge(tp_.moves, p_.blocks.size());
    if (!d_.has_errors()) execute();  // a broken program structure is not run
    ResolveResult r;
    r.toolpath = std::move(tp_);
    r.diagnostics = d_.items();
    return r;
  }

 private:
  struct CallFrame {
    std::uint32_t return_block;
    std::uint32_t start_block;
    std::int64_t remaining;
    int program;
  };

  // ---- program structure -------------------------------------------------------------
  void index_programs() {
    bool content = false;
    for (std::uint32_t i = 0; i < p_.blocks.size(); ++i) {
      const Block& b = p_.blocks[i];
      if (b.flags & kTrailer) break;
      if (b.flags & kProgramLabel) {
        const Word& w = *p_.begin_words(b);
        if (!(w.value >= 0 && w.value <= kMaxProgramNumber) || w.value != std::floor(w.value)) {
          d_.error(p_.location(b, w.offset), fmt::format("program number {} is not a whole number "
                                                         "from 0 to {}", w.value, kMaxProgramNumber));
          continue;
        }
        const int number = static_cast<int>(w.value);
        if (!content && !main_label_) {
          main_label_ = i;
        } else if (auto it = labels_.find(number); it != labels_.end()) {
          d_.error(p_.location(b, w.offset),
                   fmt::format("program {} defined twice (first at line {})", number,
                               p_.blocks[it->second].line));
        } else {
          labels_.emplace(number, i);
        }
        if (b.word_count > 1) {
          d_.error(p_.location(b, p_.begin_words(b)[1].offset),
                   "a program number line holds only the number and comments");
        }
        content = true;
        continue;
      }
      if (b.word_count > 0) content = true;
    }
  }

  void execute() {
    std::uint32_t pc = 0;
    std::vector<CallFrame> stack;
    const auto n = static_cast<std::uint32_t>(p_.blocks.size());
    while (!d_.saturated()) {
      if (pc >= n || (p_.blocks[pc].flags & kTrailer)) {
        if (!stack.empty()) {
          d_.error({pc < n ? p_.blocks[pc].line : p_.blocks.back().line, 0},
                   fmt::format("subprogram {} ends without M99", stack.back().program));
        }
        return;  // a tape or file end without M30 is accepted, as LinuxCNC does with '%'
      }
      const Block& b = p_.blocks[pc];
      if (b.flags & kProgramLabel) {
        if (main_label_ && pc == *main_label_) {
          ++pc;
          continue;
        }
        const int number = static_cast<int>(p_.begin_words(b)->value);
        if (stack.empty()) {
          d_.warning({b.line, 1}, fmt::format("main program runs into program {} without "
                                              "M30/M02; taken as its end", number));
        } else {
          d_.error({b.line, 1}, fmt::format("subprogram {} runs into program {} without M99",
                                            stack.back().program, number));
        }
        return;
      }
      if (o_.progress && tp_.executed_blocks % 65536 == 0) o_.progress(pc, n);
      // An expansion that does not end is told at the call that repeats it.
      const std::uint32_t expanding = stack.empty() ? b.line : p_.blocks[stack.front().return_block - 1].line;
      if (++tp_.executed_blocks > o_.max_executed_blocks) {
        d_.error({expanding, 1}, fmt::format("more than {} blocks executed: endless subprogram "
                                             "loop?", o_.max_executed_blocks));
        return;
      }
      if ((b.flags & kBlockDelete) && o_.block_delete) {
        ++pc;
        continue;
      }
      Flow flow = Flow::kNext;
      try {
        flow = execute_block(b);
      } catch (const BlockError& e) {
        d_.error(p_.location(b, e.offset), e.message);
      } catch (const TooManyMoves&) {
        d_.error({expanding, 1},
                 fmt::format("the program expands to more than {} moves (subprogram repeats or canned-cycle "
                             "pecks{}); --max-moves raises the bound",
                             o_.max_moves, stack.empty() ? "" : fmt::format("; reached at line {}", b.line)));
        return;
      }
      switch (flow) {
        case Flow::kNext: ++pc; break;
        case Flow::kEnd: return;
        case Flow::kCall: {
          if (call_count_ <= 0) {
            ++pc;
            break;
          }
          const auto it = labels_.find(call_program_);
          if (it == labels_.end()) {
            d_.error(p_.location(b, call_offset_),
                     fmt::format("M98 P{}: no program O{} / %{} in this file", call_program_,
                                 call_program_, call_program_));
            ++pc;
            break;
          }
          if (static_cast<int>(stack.size()) >= o_.max_subprogram_depth) {
            d_.error(p_.location(b, call_offset_),
                     fmt::format("M98 P{}: subprograms nested deeper than {} (recursion?)",
                                 call_program_, o_.max_subprogram_depth));
            return;
          }
          stack.push_back({pc + 1, it->second + 1, call_count_, call_program_});
          pc = it->second + 1;
          break;
        }
        case Flow::kReturn:
          if (stack.empty()) {
            d_.warning(p_.location(b, b.offset),
                       "M99 in the main program: taken as its end (a controller would "
                       "restart it)");
            return;
          }
          if (--stack.back().remaining > 0) {
            pc = stack.back().start_block;
          } else {
            pc = stack.back().return_block;
            stack.pop_back();
          }
          break;
      }
    }
  }

  enum class Flow { kNext, kEnd, kCall, kReturn };

  // ---- expressions ---------------------------------------------------------------------
  double eval(std::uint32_t node) {
    const ExprNode& e = p_.exprs[node];
    switch (e.op) {
      case ExprOp::kNumber: return e.number;
      case ExprOp::kParameter: return read_parameter(parameter_number(e));
      case ExprOp::kNamed:
        if (!named_set_[e.name]) {
          throw BlockError{e.offset, fmt::format("named parameter #<{}> is used before it is "
                                                 "set", p_.names[e.name])};
        }
        return named_[e.name];
      case ExprOp::kNegate: return -eval(e.lhs);
      case ExprOp::kFunction: return apply(e, eval(e.lhs));
      case ExprOp::kAtan2:
        return units::rad_to_deg(std::atan2(eval(e.lhs), eval(e.rhs)));
      default: break;
    }
    const double a = eval(e.lhs);
    const double b = eval(e.rhs);
    switch (e.op) {
      case ExprOp::kAdd: return a + b;
      case ExprOp::kSubtract: return a - b;
      case ExprOp::kMultiply: return a * b;
      case ExprOp::kDivide:
        if (b == 0) throw BlockError{e.offset, fmt::format("division by zero ({} / 0)", a)};
        return a / b;
      case ExprOp::kModulo: {
        if (b == 0) throw BlockError{e.offset, fmt::format("MOD by zero ({} MOD 0)", a)};
        double r = std::fmod(a, b);
        if (r < 0) r += std::fabs(b);
        return r;
      }
      case ExprOp::kPower:
        if (a < 0 && b != std::floor(b)) {
          throw BlockError{e.offset, fmt::format("{} ** {} is not a real number", a, b)};
        }
        return std::pow(a, b);
      case ExprOp::kEqual: return a == b;
      case ExprOp::kNotEqual: return a != b;
      case ExprOp::kGreater: return a > b;
      case ExprOp::kGreaterEqual: return a >= b;
      case ExprOp::kLess: return a < b;
      case ExprOp::kLessEqual: return a <= b;
      case ExprOp::kAnd: return a != 0 && b != 0;
      case ExprOp::kOr: return a != 0 || b != 0;
      case ExprOp::kXor: return (a != 0) != (b != 0);
      default: break;
    }
    throw BlockError{e.offset, "internal: unknown expression node"};
  }

  double apply(const ExprNode& e, double x) {
    using units::deg_to_rad;
    using units::rad_to_deg;
    auto domain = [&](const char* f) {
      return BlockError{e.offset, fmt::format("{}[{}] is outside the function's domain", f, x)};
    };
    switch (e.function) {
      case Function::kAbs: return std::fabs(x);
      case Function::kAcos:
        if (x < -1 || x > 1) throw domain("ACOS");
        return rad_to_deg(std::acos(x));
      case Function::kAsin:
        if (x < -1 || x > 1) throw domain("ASIN");
        return rad_to_deg(std::asin(x));
      case Function::kAtan: return rad_to_deg(std::atan(x));
      case Function::kCos: return std::cos(deg_to_rad(x));
      case Function::kExp: return std::exp(x);
      case Function::kFix: return std::floor(x);
      case Function::kFup: return std::ceil(x);
      case Function::kLn:
        if (x <= 0) throw domain("LN");
        return std::log(x);
      case Function::kRound: return std::round(x);
      case Function::kSin: return std::sin(deg_to_rad(x));
      case Function::kSqrt:
        if (x < 0) throw domain("SQRT");
        return std::sqrt(x);
      case Function::kTan: return std::tan(deg_to_rad(x));
    }
    return x;
  }

  int parameter_number(const ExprNode& e) {
    const double v = eval(e.lhs);
    const double r = std::round(v);
    if (std::fabs(v - r) > 1e-6 || r < 0 || r > 99999) {
      throw BlockError{e.offset, fmt::format("parameter number {} is not an integer from 0 to "
                                             "99999", v)};
    }
    return static_cast<int>(r);
  }

  double read_parameter(int number) const {
    const auto it = params_.find(number);
    return it == params_.end() ? 0.0 : it->second;  // unset parameters read 0 (#0 is null)
  }

  // ---- one block -----------------------------------------------------------------------
  void gather(const Block& b) {
    w_.clear();
    for (const Word* w = p_.begin_words(b); w != p_.end_words(b); ++w) {
      if (w->letter == '#') {
        const Assignment& a = p_.assignments[w->expr()];
        w_.assignments.emplace_back(a.target, eval(a.value));
        continue;
      }
      const double v = w->is_literal() ? w->value : eval(w->expr());
      if (!std::isfinite(v)) {
        throw BlockError{w->offset, fmt::format("word {} has the non-finite value {}", w->letter, v)};
      }
      if (w->letter == 'G' || w->letter == 'M') {
        const double scaled = w->letter == 'G' ? v * 10 : v;
        const double r = std::round(scaled);
        if (std::fabs(scaled - r) > 1e-6 || r < 0 || r > 99999) {
          throw BlockError{w->offset, fmt::format("{}{} is not a valid {} code", w->letter, v,
                                                  w->letter)};
        }
        (w->letter == 'G' ? w_.g : w_.m).push_back({static_cast<int>(r), w->offset});
        continue;
      }
      if (w->letter == 'O') continue;
      const int i = letter_index(w->letter);
      if (w_.present & (1u << i)) {
        throw BlockError{w->offset, fmt::format("word {} appears twice in the block (first at "
                                                "column {})", w->letter,
                                                w_.offset[i] - b.offset + 1)};
      }
      w_.present |= 1u << i;
      w_.value[i] = v;
      w_.offset[i] = w->offset;
      w_.has_point[i] = w->has_point();
    }
  }

  void reject_letters() {
    for (char c : {'U', 'V', 'W'}) {
      if (w_.has(c)) {
        throw BlockError{w_.at(c), fmt::format("{} axis words are not supported (ndcomp "
                                               "machines have X Y Z A B C)", c)};
      }
    }
    for (char c : {'E'}) {
      if (w_.has(c)) throw BlockError{w_.at(c), fmt::format("{} words are not supported", c)};
    }
  }

  Flow execute_block(const Block& b) {
    gather(b);
    reject_letters();
    // Modal groups: at most one G code of each group per block.
    std::array<std::optional<Located>, 16> by_group{};
    std::vector<Located> non_modal;
    for (const Located& g : w_.g) {
      const GInfo info = classify_g(g.code);
      if (!info.group) {
        if (info.refusal) throw BlockError{g.offset, fmt::format("{}: {}", g_name(g.code), info.refusal)};
        throw BlockError{g.offset, fmt::format("{} is not a G code of this dialect", g_name(g.code))};
      }
      if (*info.group == Group::kNonModal) {
        for (const Located& other : non_modal) {
          throw BlockError{g.offset, fmt::format("{} and {} are both non-modal codes of group 0 "
                                                 "in one block", g_name(other.code),
                                                 g_name(g.code))};
        }
        non_modal.push_back(g);
        continue;
      }
      auto& slot = by_group[static_cast<int>(*info.group)];
      if (slot) {
        throw BlockError{g.offset, fmt::format("{} and {} are in the same modal group",
                                               g_name(slot->code), g_name(g.code))};
      }
      slot = g;
    }
    std::array<std::optional<Located>, 8> m_by_group{};
    for (const Located& m : w_.m) {
      const MGroup group = classify_m(m.code);
      if (group == MGroup::kOther) continue;
      auto& slot = m_by_group[static_cast<int>(group)];
      if (slot && !(group == MGroup::kCoolant && slot->code != 9 && m.code != 9)) {
        throw BlockError{m.offset, fmt::format("M{} and M{} are in the same modal group",
                                               slot->code, m.code)};
      }
      slot = m;
    }
    auto group = [&](Group g) -> const std::optional<Located>& {
      return by_group[static_cast<int>(g)];
    };
    auto m_group = [&](MGroup g) -> const std::optional<Located>& {
      return m_by_group[static_cast<int>(g)];
    };
    used_ = 0;
    use('N');

    // Parameter assignments take effect once the block is read, before it executes.
    for (const auto& [target, value] : w_.assignments) {
      const ExprNode& t = p_.exprs[target];
      if (t.op == ExprOp::kNamed) {
        named_[t.name] = value;
        named_set_[t.name] = true;
      } else {
        const int number = parameter_number(t);
        if (number == 0) throw BlockError{t.offset, "#0 is the null parameter and cannot be set"};
        params_[number] = value;
      }
    }

    // Units first: every number of the block, F included, is read in the block's units.
    if (const auto& g = group(Group::kUnits)) inch_ = g->code == 200;
    if (const auto& g = group(Group::kFeedMode)) {
      const FeedMode mode = g->code == 930   ? FeedMode::kInverseTime
                            : g->code == 950 ? FeedMode::kPerRevolution
                                             : FeedMode::kPerMinute;
      if (mode != feed_mode_) feed_ = 0;  // a feed of another mode means nothing in this one
      feed_mode_ = mode;
    }
    if (w_.has('F')) {
      use('F');
      const double f = w_['F'];
      if (f < 0) throw BlockError{w_.at('F'), fmt::format("negative feed F{}", f)};
      feed_ = feed_mode_ == FeedMode::kInverseTime ? f / units::kSecondsPerMinute
              : feed_mode_ == FeedMode::kPerMinute ? f * unit_scale() / units::kSecondsPerMinute
                                                   : f * unit_scale();
    }
    if (w_.has('S')) use('S');
    if (w_.has('T')) {
      use('T');
      next_tool_ = static_cast<int>(whole('T', 0, 99999, "tool number"));
    }
    bool stops = false;
    if (m_group(MGroup::kToolChange)) {
      tool_ = next_tool_;
      stops = true;
    }
    for (const Located& m : w_.m) {
      if (classify_m(m.code) != MGroup::kSubprogram) stops = true;  // waits for completion
      if (known_machine_function(m.code)) {
        for (char c : {'P', 'Q', 'L'}) use(c);  // LinuxCNC's outputs and waits (M62-M68) take them
      }
      if (classify_m(m.code) != MGroup::kOther || known_machine_function(m.code)) continue;
      if (const KinematicCode* k = kinematic_code(m.code)) {
        kinematics_rtcp_ = k->rtcp;
      } else {
        d_.warning(p_.location(b, m.offset),
                   fmt::format("M{} is not a code of this dialect: taken as a machine function that stops "
                               "the motion, the kinematic mode unchanged (a machine file's [dialect] table "
                               "maps RTCP codes)", m.code));
      }
    }

    if (non_modal.size() == 1 && (non_modal[0].code == 40)) {
      use('P');
      if (!w_.has('P')) throw BlockError{non_modal[0].offset, "G04 needs the dwell time P [s]"};
      const double t = w_['P'];
      if (t < 0) throw BlockError{w_.at('P'), fmt::format("negative dwell time P{}", t)};
      push_dwell(b, t);
    }
    if (const auto& g = group(Group::kPlane)) {
      plane_ = g->code == 170 ? Plane::kXY : g->code == 180 ? Plane::kZX : Plane::kYZ;
    }
    if (const auto& g = group(Group::kToolLength)) {
      if (g->code == 490) {
        tool_length_ = ToolLength::kOff;
        length_offset_ = 0;
      } else {
        tool_length_ = g->code == 434 ? ToolLength::kRtcp : ToolLength::kLength;
        use('H');
        length_offset_ = w_.has('H') ? static_cast<int>(whole('H', 0, 99999, "length offset")) : tool_;
      }
    }
    if (const auto& g = group(Group::kWorkOffset)) {
      int index = g->code / 10 - 53;  // G54 -> 1
      if (g->code == 541) {
        use('P');
        if (!w_.has('P')) throw BlockError{g->offset, "G54.1 needs P1, P2, ... (the additional work offset)"};
        index = 6 + static_cast<int>(whole('P', 1, 300, "additional work offset"));
      }
      select_work_offset(index);
    }
    if (const auto& g = group(Group::kPathControl)) {
      exact_stop_ = g->code == 610;
      if (g->code == 640) use('P'), use('Q');
    }
    if (group(Group::kLookAhead)) use('P'), use('Q');  // G05.1 Q1 / G08 P1: on or off
    if (const auto& g = group(Group::kDistance)) incremental_ = g->code == 910;
    if (const auto& g = group(Group::kArcDistance)) absolute_ijk_ = g->code == 901;
    if (const auto& g = group(Group::kMotion)) {
      if (const auto& c = group(Group::kCannedCycle); c && c->code != 800) {
        throw BlockError{c->offset, fmt::format("{} and {} in one block: a motion code cancels "
                                                "the cycle", g_name(g->code), g_name(c->code))};
      }
      motion_ = g->code;
      cancel_cycle();
    }
    if (const auto& g = group(Group::kCannedCycle)) {
      if (g->code == 800) cancel_cycle();
      else cycle_ = g->code;
    }
    if (const auto& g = group(Group::kReturnMode)) retract_to_r_ = g->code == 990;

    const bool axes = (w_.present & axis_mask()) != 0;
    const bool g53 = !non_modal.empty() && non_modal[0].code == 530;
    bool axes_consumed = false;
    if (!non_modal.empty() && !g53 && non_modal[0].code != 40 && non_modal[0].code != 90) {
      const Located& g = non_modal[0];
      if (axes && group(Group::kMotion)) {
        throw BlockError{g.offset, fmt::format("{} and {} both use the axis words of the block",
                                               g_name(g.code), g_name(group(Group::kMotion)->code))};
      }
      axes_consumed = true;
      non_modal_axes(b, g);
    }
    if (axes && !axes_consumed) {
      if (cycle_ != 0 && !g53) canned_cycle(b);
      else motion(b, g53);
    } else if (g53) {
      throw BlockError{non_modal[0].offset, "G53 needs axis words"};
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
        if (w_.has('P')) throw BlockError{w_.at('P'), "M99 P (return to a sequence number) is not supported"};
        flow = Flow::kReturn;
      }
    }
    for (char c : {'P', 'Q', 'L', 'D', 'H'}) {
      if (w_.has(c) && !(used_ & (1u << letter_index(c)))) {
        d_.warning(p_.location(b, w_.at(c)), fmt::format("{} word has no effect in this block", c));
      }
    }
    return flow;
  }

  // G10, G28, G30, G92 and family.
  void non_modal_axes(const Block& b, const Located& g) {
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
          if (named[i]) via[i] = incremental_ ? pos_[i] + given[i] : given[i];
        }
        if (any) push_rapid(b, via);
        AxisVector target = via;
        const AxisVector o = origin();
        for (int i = 0; i < kAxisCount; ++i) {
          if (named[i] || !any) target[i] = home[i] - o[i];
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

  void motion(const Block& b, bool g53) {
    AxisVector target = pos_;
    const AxisVector o = origin();
    if (g53 && incremental_) throw BlockError{g_offset(530), "G53 in incremental mode G91"};
    for (int i = 0; i < kAxisCount; ++i) {
      if (!w_.has(kAxisLetters[i])) continue;
      tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << i));
      const double v = axis_word(i);
      target[i] = g53 ? v - o[i] : incremental_ ? pos_[i] + v : v;
    }
    if (g53 && motion_ != 0 && motion_ != 10) {
      throw BlockError{g_offset(530), "G53 works with G00 or G01 only"};
    }
    const bool feed_move = motion_ != 0;
    if (feed_move) {
      if (feed_mode_ == FeedMode::kInverseTime && !w_.has('F')) {
        throw BlockError{motion_offset(), fmt::format("{} under G93 inverse time needs F in "
                                                          "the block", g_name(motion_))};
      }
      if (feed_ <= 0) {
        throw BlockError{motion_offset(), fmt::format("{} with no feed rate: program F",
                                                          g_name(motion_))};
      }
    }
    Move mv = base_move(b, motion_ == 0    ? MoveKind::kRapid
                           : motion_ == 10 ? MoveKind::kLinear
                           : motion_ == 20 ? MoveKind::kArcCw
                                           : MoveKind::kArcCcw);
    mv.end = target;
    if (g53) mv.flags |= kMachineCoords;
    if (g_offset(90) != kNone) mv.flags |= kExactStop;
    if (motion_ == 20 || motion_ == 30) {
      mv.arc = static_cast<std::uint32_t>(tp_.arcs.size());
      tp_.arcs.push_back(arc(target));
    }
    append(mv);
    pos_ = target;
  }

  // ---- canned cycles (LinuxCNC / Fanuc semantics) -------------------------------------------
  void cancel_cycle() {
    cycle_ = 0;
    cycle_r_.reset();
    cycle_bottom_.reset();
    cycle_q_.reset();
    cycle_dwell_s_.reset();
  }

  /// One cycle block: a rise to R when below it, then per repeat (L): position in the plane at
  /// the current height, down to R, the cycle's own motion, back to the clearance height
  /// (G98: the height before the block, or R when that was lower; G99: R). In G91, X Y and R
  /// are increments from the current point and the bottom an increment from R.
  void canned_cycle(const Block& b) {
    const PlaneAxes pa = plane_axes(plane_);
    const int d = pa.normal;  // the drilling axis: Z in G17, Y in G18, X in G19
    const char dl = kAxisLetters[d];
    const std::uint32_t at = g_offset(cycle_) != kNone ? g_offset(cycle_) : first_axis_offset();
    const std::string name = g_name(cycle_);
    if (feed_mode_ == FeedMode::kInverseTime) {
      throw BlockError{at, fmt::format("{} cannot run under G93 inverse time", name)};
    }
    for (int i = kA; i < kAxisCount; ++i) {
      if (w_.has(kAxisLetters[i])) {
        throw BlockError{w_.at(kAxisLetters[i]), fmt::format("{} word in canned cycle {}",
                                                             kAxisLetters[i], name)};
      }
    }
    use('R'), use('L'), use('P'), use('Q');
    if (w_.has('R')) cycle_r_ = linear_word('R');
    if (w_.has(dl)) cycle_bottom_ = linear_word(dl);
    if (w_.has('Q')) cycle_q_ = linear_word('Q');
    if (w_.has('P')) cycle_dwell_s_ = w_['P'];
    if (!cycle_r_) throw BlockError{at, fmt::format("{} needs R, the retract plane", name)};
    if (!cycle_bottom_) throw BlockError{at, fmt::format("{} needs {}, the hole bottom", name, dl)};
    if (feed_ <= 0) throw BlockError{at, fmt::format("{} with no feed rate: program F", name)};
    const bool pecks = cycle_ == 730 || cycle_ == 830;
    if (pecks && (!cycle_q_ || *cycle_q_ <= 0)) {
      throw BlockError{at, fmt::format("{} needs a positive peck depth Q", name)};
    }
    const bool dwells = cycle_ == 820 || cycle_ == 860 || cycle_ == 890;
    if (dwells && (!cycle_dwell_s_ || *cycle_dwell_s_ < 0)) {
      throw BlockError{at, fmt::format("{} needs the dwell time P [s]", name)};
    }
    // Repeats are bounded: each makes moves within this one block.
    const int repeats = w_.has('L') ? static_cast<int>(whole('L', 0, 10000, "cycle repeat count")) : 1;
    double height = pos_[d];
    const double r = incremental_ ? height + *cycle_r_ : *cycle_r_;
    const double bottom = incremental_ ? r + *cycle_bottom_ : *cycle_bottom_;
    if (bottom > r) {
      throw BlockError{at, fmt::format("{} hole bottom {}{:.4f} mm is above the R plane {:.4f} mm",
                                       name, dl, bottom, r)};
    }
    tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << d));
    auto along = [&](double value) {
      AxisVector t = pos_;
      t[d] = value;
      return t;
    };
    if (height < r) {
      push_rapid(b, along(r));
      height = r;
    }
    const double clear = retract_to_r_ ? r : height;
    for (int k = 0; k < repeats; ++k) {
      // Position in the plane at the current height, then down to R.
      AxisVector hole = pos_;
      for (int axis : {pa.first, pa.second}) {
        const char c = kAxisLetters[axis];
        if (!w_.has(c)) continue;
        tp_.axes_used = static_cast<std::uint8_t>(tp_.axes_used | (1u << axis));
        hole[axis] = incremental_ ? pos_[axis] + axis_word(axis) : axis_word(axis);
      }
      push_rapid(b, hole);
      if (pos_[d] != r) push_rapid(b, along(r));
      drill(b, r, bottom, clear, along);
    }
  }

  template <typename Along>
  void drill(const Block& b, double r, double bottom, double clear, Along along) {
    // The cycles as LinuxCNC and Fanuc run them: G81 drill, G82 drill and dwell, G73 chip
    // breaking, G83 peck (out to the clearance height between pecks), G85 bore (feed out),
    // G86 bore and dwell (rapid out), G89 bore, dwell, feed out.
    // Retraction of G73 and approach clearance of G83 (LinuxCNC: 0.010 in, = 0.254 mm).
    constexpr double kPeckClearanceMm = 0.254;
    auto feed_to = [&](double h) { push_move(b, MoveKind::kLinear, along(h)); };
    auto rapid_to = [&](double h) { push_rapid(b, along(h)); };
    switch (cycle_) {
      case 730:
      case 830:
        for (double depth = r - *cycle_q_; depth > bottom; depth -= *cycle_q_) {
          feed_to(depth);
          if (cycle_ == 830) rapid_to(clear);  // G83 clears chips; G73 only breaks them
          rapid_to(depth + kPeckClearanceMm);
        }
        feed_to(bottom);
        rapid_to(clear);
        return;
      case 810: feed_to(bottom); rapid_to(clear); return;
      case 820: case 860:
        feed_to(bottom);
        push_dwell(b, *cycle_dwell_s_);
        rapid_to(clear);
        return;
      case 850: case 890:
        feed_to(bottom);
        if (cycle_ == 890) push_dwell(b, *cycle_dwell_s_);
        feed_to(clear);
        return;
      default: return;
    }
  }

  Arc arc(const AxisVector& target) {
    // In-plane axes (first, second), the normal axis, and the centre offset letters.
    const PlaneAxes pa = plane_axes(plane_);
    const int a1 = pa.first, a2 = pa.second, an = pa.normal;
    const char l1 = "IJK"[a1], l2 = "IJK"[a2];  // centre offset letters of the in-plane axes
    const bool cw = motion_ == 20;
    const std::uint32_t at = motion_offset();
    Arc a;
    const double s1 = pos_[a1], s2 = pos_[a2];
    const double e1 = target[a1], e2 = target[a2];
    double c1, c2;
    if (w_.has('P')) {
      use('P');
      a.turns = static_cast<std::int32_t>(whole('P', 1, 10000, "arc turn count"));
    }
    if (w_.has('R')) {
      use('R');
      if (w_.has(l1) || w_.has(l2)) {
        throw BlockError{w_.at('R'), "arc with both R and a centre offset"};
      }
      const double r = w_['R'] * unit_scale();
      if (std::fabs(r) > kLargestRadiusMm) {  // its centre is lost in rounding: a line, or a circle of 6e63 mm
        throw BlockError{w_.at('R'), fmt::format("R{:g} mm is larger than any machine's arc (at most {:g} mm); "
                                                 "program a line", std::fabs(r), kLargestRadiusMm)};
      }
      const double d1 = e1 - s1, d2 = e2 - s2;
      const double chord = std::hypot(d1, d2);
      if (chord < 1e-9) {
        throw BlockError{w_.at('R'), "R arc with end point equal to start: a full circle needs "
                                     "I J K"};
      }
      const double half = chord / 2;
      if (half > std::fabs(r) + std::max(arc_tolerance_mm(),
                                         o_.arc_radius_tolerance_rel * std::fabs(r))) {
        throw BlockError{w_.at('R'), fmt::format("R{:.4f} mm is less than half the chord "
                                                 "{:.4f} mm", std::fabs(r), half)};
      }
      const double h = std::sqrt(std::max(0.0, r * r - half * half));
      const double side = (cw ? -1.0 : 1.0) * (r > 0 ? 1.0 : -1.0);
      c1 = s1 + d1 / 2 - side * h * d2 / chord;
      c2 = s2 + d2 / 2 + side * h * d1 / chord;
    } else {
      if (!w_.has(l1) && !w_.has(l2)) {
        throw BlockError{at, fmt::format("{} in the {} plane needs {} {} or R", g_name(motion_),
                                         plane_name(), l1, l2)};
      }
      const double o1 = w_.has(l1) ? ijk(l1) : 0.0;
      const double o2 = w_.has(l2) ? ijk(l2) : 0.0;
      c1 = (absolute_ijk_ ? 0.0 : s1) + o1;
      c2 = (absolute_ijk_ ? 0.0 : s2) + o2;
    }
    use(l1), use(l2);
    const char normal_letter = "IJK"[an];
    if (w_.has(normal_letter)) {
      throw BlockError{w_.at(normal_letter), fmt::format("{} is not a centre offset in the {} plane",
                                                         normal_letter, plane_name())};
    }
    a.start_radius_mm = std::hypot(s1 - c1, s2 - c2);
    a.end_radius_mm = std::hypot(e1 - c1, e2 - c2);
    const double tol = std::max(arc_tolerance_mm(),
                                o_.arc_radius_tolerance_rel * a.start_radius_mm);
    if (a.start_radius_mm < 1e-9) throw BlockError{at, "arc with zero radius"};
    if (std::fabs(a.end_radius_mm - a.start_radius_mm) > tol) {
      throw BlockError{at, fmt::format("{} end radius {:.4f} mm differs from start {:.4f} mm "
                                       "(tol {:.4f} mm)", g_name(motion_), a.end_radius_mm,
                                       a.start_radius_mm, tol)};
    }
    a.center[a1] = c1;
    a.center[a2] = c2;
    a.center[an] = pos_[an];
    return a;
  }

  const char* plane_name() const {
    return plane_ == Plane::kXY ? "G17 XY" : plane_ == Plane::kZX ? "G18 ZX" : "G19 YZ";
  }

  /// Offset of G code `code10` in this block, or kNone.
  std::uint32_t g_offset(int code10) const {
    for (const Located& g : w_.g) {
      if (g.code == code10) return g.offset;
    }
    return kNone;
  }
  /// Where to point at for a motion error: the motion G code, else the first axis word.
  std::uint32_t motion_offset() const {
    for (int code : {20, 30, 10, 0}) {
      if (g_offset(code) != kNone) return g_offset(code);
    }
    return first_axis_offset();
  }
  void use(char c) { used_ |= 1u << letter_index(c); }

  /// Word c as a whole number from lo to hi; an error naming the word and the range otherwise.
  long long whole(char c, long long lo, long long hi, const char* what) const {
    const double v = w_[c];
    if (!(v >= static_cast<double>(lo) && v <= static_cast<double>(hi)) || v != std::floor(v)) {
      throw BlockError{w_.at(c), fmt::format("{}{} is not a valid {} (a whole number from {} to {})",
                                             c, v, what, lo, hi)};
    }
    return static_cast<long long>(v);
  }

  // ---- helpers ---------------------------------------------------------------------------
  double unit_scale() const { return inch_ ? kMmPerInch : 1.0; }
  double arc_tolerance_mm() const {
    return inch_ ? o_.arc_radius_tolerance_inch * kMmPerInch : o_.arc_radius_tolerance_mm;
  }

  /// Axis word i in internal units: mm (inch and integer units applied) or radians.
  double axis_word(int i) const {
    const char c = kAxisLetters[i];
    const double v = w_[c];
    if (is_rotary(i)) {
      const double deg = w_.has_point[letter_index(c)] ? v : v * o_.integer_unit;
      return units::deg_to_rad(deg);  // rotary words are degrees, never inch-scaled
    }
    return linear_word(c);
  }

  double linear_word(char c) const {
    const double v = w_[c];
    return (w_.has_point[letter_index(c)] ? v : v * o_.integer_unit) * unit_scale();
  }
  double ijk(char c) const { return linear_word(c); }

  std::uint32_t axis_mask() const {
    std::uint32_t m = 0;
    for (char c : kAxisLetters) m |= 1u << letter_index(c);
    return m;
  }

  std::uint32_t first_axis_offset() const {
    for (char c : kAxisLetters) {
      if (w_.has(c)) return w_.at(c);
    }
    return w_.g.empty() ? 0 : w_.g.front().offset;
  }

  AxisVector origin() const {
    AxisVector o{};
    for (int i = 0; i < kAxisCount; ++i) o[i] = work_offsets_[work_offset_][i] + g92_[i];
    return o;
  }
  AxisVector to_machine(const AxisVector& work) const {
    AxisVector m{};
    const AxisVector o = origin();
    for (int i = 0; i < kAxisCount; ++i) m[i] = work[i] + o[i];
    return m;
  }
  /// After the origin changed: the tool stays where it is in the machine.
  void reframe(const AxisVector& machine) {
    const AxisVector o = origin();
    for (int i = 0; i < kAxisCount; ++i) pos_[i] = machine[i] - o[i];
  }
  void select_work_offset(int index) {
    const AxisVector machine = to_machine(pos_);
    if (static_cast<std::size_t>(index) >= work_offsets_.size()) work_offsets_.resize(index + 1);
    work_offset_ = index;
    reframe(machine);
  }

  std::uint16_t current_frame() {
    Frame f;
    f.origin = origin();
    f.work_offset = static_cast<std::uint16_t>(work_offset_);
    f.tool = static_cast<std::uint16_t>(std::clamp(tool_, 0, 65535));
    f.length_offset = static_cast<std::uint16_t>(std::clamp(length_offset_, 0, 65535));
    const Frame& last = tp_.frames.back();
    if (last.origin == f.origin && last.work_offset == f.work_offset && last.tool == f.tool &&
        last.length_offset == f.length_offset) {
      return static_cast<std::uint16_t>(tp_.frames.size() - 1);
    }
    if (tp_.moves.empty()) {
      tp_.frames.back() = f;
      return 0;
    }
    if (tp_.frames.size() >= 65535) throw BlockError{0, "more than 65535 distinct work frames"};
    tp_.frames.push_back(f);
    return static_cast<std::uint16_t>(tp_.frames.size() - 1);
  }

  Move base_move(const Block& b, MoveKind kind) {
    Move mv;
    mv.kind = kind;
    mv.block = static_cast<std::uint32_t>(&b - p_.blocks.data());
    mv.plane = plane_;
    mv.feed_mode = feed_mode_;
    mv.feed = kind == MoveKind::kRapid ? 0.0 : feed_;
    mv.tool_length = kinematics_rtcp_ ? ToolLength::kRtcp : tool_length_;
    mv.frame = current_frame();
    if (tp_.moves.empty()) tp_.start = pos_;
    if (exact_stop_) mv.flags |= kExactStop;
    return mv;
  }

  void append(const Move& mv) {
    if (tp_.moves.size() >= o_.max_moves) throw TooManyMoves{};
    tp_.moves.push_back(mv);
  }
  void push_move(const Block& b, MoveKind kind, const AxisVector& target) {
    Move mv = base_move(b, kind);
    mv.end = target;
    append(mv);
    pos_ = target;
  }
  void push_rapid(const Block& b, const AxisVector& target) { push_move(b, MoveKind::kRapid, target); }
  void push_dwell(const Block& b, double seconds) {
    Move mv = base_move(b, MoveKind::kDwell);
    mv.end = pos_;
    mv.feed = seconds;
    append(mv);
  }

  const Program& p_;
  const ResolveOptions& o_;
  Diagnostics d_;
  Toolpath tp_;
  BlockWords w_;
  std::uint32_t used_ = 0;  // letters the current block consumed
  std::optional<std::uint32_t> main_label_;
  std::unordered_map<int, std::uint32_t> labels_;
  std::unordered_map<int, double> params_;
  std::vector<double> named_;
  std::vector<bool> named_set_;
  // Modal state.
  bool inch_ = false;
  bool incremental_ = false;
  bool absolute_ijk_ = false;
  bool exact_stop_ = false;
  Plane plane_ = Plane::kXY;
  FeedMode feed_mode_ = FeedMode::kPerMinute;
  double feed_ = 0;
  int motion_ = 0;
  int cycle_ = 0;  // active canned cycle (G code x 10), 0 for none
  bool retract_to_r_ = false;  // G99
  std::optional<double> cycle_r_, cycle_bottom_, cycle_q_, cycle_dwell_s_;  // [mm], [s]
  ToolLength tool_length_ = ToolLength::kOff;  // G43 G43.4 G49
  bool kinematics_rtcp_ = false;                // the dialect's kinematic M codes (M428 M429)

  const KinematicCode* kinematic_code(int m) const {
    const KinematicCode* found = nullptr;
    for (const KinematicCode& k : o_.kinematic_codes) found = k.m == m ? &k : found;
    return found;
  }
  int length_offset_ = 0;
  int tool_ = 0;
  int next_tool_ = 0;
  AxisVector pos_{};
  int work_offset_ = 1;
  std::vector<AxisVector> work_offsets_;
  AxisVector g92_{};
  AxisVector g92_saved_{};
  AxisVector home_{};    // G28 reference point, machine coordinates
  AxisVector home30_{};  // G30
  // Pending subprogram call.
  int call_program_ = 0;
  std::int64_t call_count_ = 0;
  std::uint32_t call_offset_ = 0;
};

}  // namespace

bool ResolveResult::ok() const {
  return std::none_of(diagnostics.begin(), diagnostics.end(),
                      [](const Diagnostic& d) { return d.severity == Severity::kError; });
}

ResolveResult resolve(const Program& program, const ResolveOptions& options) {
  return Resolver(program, options).run();
}

}  // namespace ndcomp::nc
