#pragma once
// The resolver: executes a Program's blocks as the controller would and records the Toolpath.
// One class, its members defined by phase: resolve.cpp (the program's structure, the execute
// loop, one block, its motion and moves), calls.cpp (o-word control flow, M98 and G65 calls,
// GOTO), expressions.cpp (parameters and expressions), canned_cycles.cpp, arcs.cpp,
// work_frames.cpp (work offsets, G92, tool length, frames) and straight_code.cpp.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "arcs.hpp"
#include "codes.hpp"
#include "control_flow.hpp"
#include "modal_state.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/parser/resolve.hpp"

namespace ndcomp::nc::detail {

using units::kMmPerInch;

inline constexpr int kLetters = 28;                       // A-Z, then LinuxCNC's polar words @ (distance) and ^ (angle)
inline constexpr long long kMaxProgramNumber = 99999999;  // O / % numbers: eight digits
inline int letter_index(char c) { return c == '@' ? 26 : c == '^' ? 27 : c - 'A'; }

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

/// The program's expansion reached ResolveOptions::max_moves: resolving stops.
struct TooManyMoves {};

/// #1-#30: the arguments of an o-word call, local to it.
inline constexpr int kLocalParameters = 30;
/// #1-#33: the local variables of a G65 macro call (Fanuc).
inline constexpr int kMacroLocals = 33;
/// Fanuc: G65 calls nest four deep.
inline constexpr int kMacroCallDepth = 4;
/// A vacant parameter (Fanuc's <vacant>: #0, a G65 argument not given), stored as this NaN.
inline constexpr double kVacant = std::numeric_limits<double>::quiet_NaN();
/// Straight code writes a computed value below this as 0: its digits would be longer than the
/// 63 a number may have (NC programs have no exponents).
inline constexpr double kStraightZero = 1e-20;
/// Fanuc's #3000: setting it raises a user alarm, which stops the program (in a program that
/// uses macro B; to LinuxCNC it is a parameter like any other).
inline constexpr int kAlarmParameter = 3000;

/// G65's argument specification I: the local variable of each letter A..Z (0: not an argument).
/// I, J and K given more than once follow specification II: set k (0..9) to #(4 + 3k) .. #(6 + 3k).
inline constexpr std::array<int, 26> kMacroArgument{1, 2, 3, 7,  8,  9,  0,  11, 4,  5,  6,  0,  13,
                                                    0, 0, 0, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26};
/// LinuxCNC's numbered parameters are #1..#5602 (EXISTS answers by it).
inline constexpr double kLinuxCncParameters = 5602;

/// A named parameter: local to its call level (no leading '_'), global, or one of LinuxCNC's
/// read-only predefined ones, which read the interpreter's state.
enum class Predefined : std::uint8_t {
  kLocal,
  kGlobal,
  kX,
  kY,
  kZ,
  kA,
  kB,
  kC,  // position in the work frame, program units
  kAbsX,
  kAbsY,
  kAbsZ,
  kAbsA,
  kAbsB,
  kAbsC,  // position in machine coordinates
  kLine,
  kCallLevel,
  kTask,
  kCoordSystem,
  kMotionMode,
  kPlane,
  kFeed,
  kMetric,
  kImperial,
  kAbsolute,
  kIncremental,
  kInverseTime,
  kUnitsPerMinute,
  kUnitsPerRev,
  kIjkAbsolute,
  kCurrentTool,
  kSelectedTool,
  kToolOffset,
  kRetractRPlane,
  kRetractOldZ,
};

/// The kind of a named parameter of this name.
Predefined predefined_kind(const std::string& name);

class Resolver {
 public:
  Resolver(const Program& p, const ResolveOptions& o);

  ResolveResult run();

 private:
  /// A file whose blocks run: the program (source 0) or a subroutine file it calls.
  struct Source {
    std::unique_ptr<Program> owned;  // subroutine files; the program is the caller's
    const Program* program = nullptr;
    detail::ControlLinks links;
    std::vector<std::uint32_t> name_ids;  // Program::names index -> named parameter id
    // GOTO's targets, found at the first GOTO: (the block starting its program << 32 | N) -> the
    // block numbered so, kNone where two are; and the block starting each block's program.
    std::unordered_map<std::uint64_t, std::uint32_t> numbered;
    std::vector<std::uint32_t> program_of_block;
  };

  /// A running repeat loop: its `repeat` control and the passes left.
  struct RepeatCount {
    std::uint32_t control;
    std::int64_t left;
  };

  /// A call in progress: M98 (Fanuc; parameters global), G65 (Fanuc macro B; #1-#33 local) or
  /// an o-word call (LinuxCNC; #1-#30, named parameters without '_' and running repeats local).
  struct CallFrame {
    bool oword = false;
    bool macro = false;              // G65
    std::uint32_t source = 0;        // the caller's
    std::uint32_t return_block = 0;  // in the caller's source
    // M98, G65
    std::uint32_t start_block = 0;
    std::int64_t remaining = 0;
    int program = 0;
    // G65: the caller's locals, and the arguments each pass starts from (kVacant: not given)
    std::array<std::optional<double>, kMacroLocals> caller_locals{};
    std::array<double, kMacroLocals> arguments{};
    // o-word call
    std::uint32_t sub_source = 0, sub_control = 0;
    std::array<double, kLocalParameters> saved_locals{};
    std::vector<std::pair<std::uint32_t, double>> saved_named;
    std::vector<RepeatCount> saved_repeats;
  };

  void error(SourceLocation at, std::string message) { d_.error(p_->file, at, std::move(message)); }
  void warning(SourceLocation at, std::string message) { d_.warning(p_->file, at, std::move(message)); }

  void add_source(const Program& program, std::unique_ptr<Program> owned);

  std::uint32_t named_id(const std::string& name);

  // ---- program structure (resolve.cpp) ----
  void index_programs();

  void execute();

  // ---- the call stack: o-word control flow (LinuxCNC; calls.cpp) ----
  const Program& main() const { return *sources_[0].program; }
  const detail::ControlLinks& links() const { return sources_[src_].links; }
  std::uint32_t block_of(std::uint32_t control) const { return p_->controls[control].block; }
  std::uint32_t index_of(const Control& c) const { return static_cast<std::uint32_t>(&c - p_->controls.data()); }

  std::string control_name(std::uint32_t source, std::uint32_t control) const {
    const Program& p = *sources_[source].program;
    return fmt::format("o{} sub", detail::written_label(p.labels[p.controls[control].label]));
  }

  /// Runs one o-word line: sets pc_ to the block that runs next.
  void run_control(const Control& c);

  void call(const Control& c);

  void return_from(const Control& c);

  /// The `sub` of `label`: in this file, the program, a subroutine file read before, or
  /// `label`.ngc on the subroutine path (as LinuxCNC's SUBROUTINE_PATH), then beside the program.
  std::pair<std::uint32_t, std::uint32_t> find_sub(const Control& c, const std::string& label);

  std::uint32_t load(const Control& c, const std::string& file);

  // ---- the call stack: macro B (Fanuc; calls.cpp) ----
  /// The G65 of a macro call block; nullptr for any other block.
  const Word* macro_call_word(const Block& b) const;

  /// `G65 P.. L.. <arguments>`: runs program P as a macro L times, with #1-#33 its own: the
  /// arguments (specification I, and II for repeated I J K), the rest vacant. The caller's
  /// come back at its M99.
  void call_macro(const Block& b, const Word& g65);

  void set_macro_locals(const std::array<double, kMacroLocals>& values) {
    for (int k = 0; k < kMacroLocals; ++k) params_[k + 1] = values[k];
  }

  /// The first block of program `number` (after its O / % line) for M98 and G65, which call
  /// programs of the main file only; none where it has no such program.
  std::optional<std::uint32_t> program_start(int number) const;
  static std::string no_program(const char* call, int number);  ///< the error where it has none

  void restore_locals(const std::array<std::optional<double>, kMacroLocals>& values);

  /// The block a GOTO goes to: the one numbered N n in the same program (O/% number to the
  /// next), never into a DO loop the GOTO is outside of (Fanuc: out of a loop only).
  std::uint32_t goto_target(const Control& c);

  /// The block numbered N n in the program of block `from` (of the running file), for a jump
  /// from there (`what` says which, at `offset`): never into a DO loop `from` is outside of.
  std::uint32_t numbered_block(std::uint32_t n, std::uint32_t from, std::uint32_t offset, const std::string& what);

  /// The block's sequence number (its literal N word); none where it has no N.
  std::optional<std::uint32_t> sequence_number(const Block& b) const;

  void index_sequence_numbers(Source& source) const;

  int oword_depth() const {
    return static_cast<int>(std::count_if(stack_.begin(), stack_.end(), [](const CallFrame& f) { return f.oword; }));
  }

  void switch_to(std::uint32_t source) {
    src_ = source;
    p_ = sources_[source].program;
  }

  // ---- expressions and parameters (expressions.cpp) ----
  void set_named(const std::string& name, double value);
  /// The id of a `#<name>` node of the running file.
  std::uint32_t named_of(const ExprNode& e) const { return sources_[src_].name_ids[e.name]; }
  bool is_global(std::uint32_t id) const { return named_kind_[id] != Predefined::kLocal; }

  double eval(std::uint32_t node);

  double apply(const ExprNode& e, double x);

  /// A predefined named parameter's value; nothing for the others.
  std::optional<double> predefined_value(Predefined kind) const;

  int parameter_number(const ExprNode& e);

  /// A parameter's value: unset ones read 0 (LinuxCNC), and so do vacant ones (#0; Fanuc reads
  /// <vacant> as 0 in arithmetic).
  double read_parameter(int number) const {
    const auto it = params_.find(number);
    return it == params_.end() || std::isnan(it->second) ? 0.0 : it->second;
  }

  /// Whether `node` quotes a vacant parameter: `#0`, `#1` where #1 is vacant, or its negation.
  /// Only a quotation keeps the vacancy; any operation reads it as 0 (Fanuc).
  bool vacant(std::uint32_t node);

  /// The value of an assignment or an argument: nothing where it quotes a vacant parameter.
  std::optional<double> quoted(std::uint32_t node, std::uint32_t offset);

  /// The block's parameter assignments (gathered): they take effect once the block is read,
  /// before it executes.
  void apply_assignments(const Block& b);

  // The comment of an alarm block (`#3000 = 1 (NO TOOL LENGTH)`), as the controller shows it.
  std::string alarm_message(const Block& b) const;

  /// Where the run goes after a block: on, to the end, into a call, back from one.
  enum class Flow { kNext, kEnd, kCall, kReturn };

  // ---- straight code (ResolveOptions::straight_code; straight_code.cpp) ----
  struct StraightWord {
    char letter;
    double value;
    std::string text;
  };

  void record_straight(const Word& w, double v);

  /// The block just run, as straight code: its text where all its words are literal, else its
  /// words with their values (no assignments; no M98/M99 and their P L, whose call is unrolled).
  void write_straight(const Block& b, Flow flow);

  StraightCode finish_straight_code();

  // ---- one block (resolve.cpp) ----
  void gather(const Block& b);

  void reject_letters();

  Flow execute_block(const Block& b);

  // G10, G28, G30, G92 and family.
  void non_modal_axes(const Block& b, const Located& g);

  /// A block of an arc mode with an in-plane centre offset and no axis words: a full circle
  /// (LinuxCNC, as `G2 I5` or a later `J1`).
  bool full_circle() const;

  static bool rotary_only(const AxisVector& from, const AxisVector& to);

  void motion(const Block& b, bool g53);

  // ---- canned cycles (LinuxCNC / Fanuc semantics; canned_cycles.cpp) ----
  void cancel_cycle();

  /// One cycle block: a rise to R when below it, then per repeat (L): position in the plane at
  /// the current height, down to R, the cycle's own motion, back to the clearance height
  /// (G98: the height before the block, or R when that was lower; G99: R). In G91, X Y and R
  /// are increments from the current point and the bottom an increment from R.
  void canned_cycle(const Block& b);

  template <typename Along>
  void drill(const Block& b, double r, double bottom, double clear, Along along);

  // ---- arcs (arcs.cpp) ----
  /// The arc of this block's words from the current point to `target` (arc_of), or a BlockError
  /// at the word to blame.
  Arc arc(const AxisVector& target);

  // ---- the block's words (resolve.cpp) ----
  /// Offset of G code `code10` in this block, or kNone.
  std::uint32_t g_offset(int code10) const;
  /// Where to point at for a motion error: the motion G code, else the first axis word.
  std::uint32_t motion_offset() const;
  void use(char c) { used_ |= 1u << letter_index(c); }

  /// Word c as a whole number from lo to hi; an error naming the word and the range otherwise.
  long long whole(char c, long long lo, long long hi, const char* what) const;

  double unit_scale() const { return modal_.inch ? kMmPerInch : 1.0; }
  double arc_tolerance_mm() const {
    return modal_.inch ? o_.arc_radius_tolerance_inch * kMmPerInch : o_.arc_radius_tolerance_mm;
  }

  /// Axis word i in internal units: mm (inch and integer units applied) or radians.
  double axis_word(int i) const;

  double linear_word(char c) const {
    const double v = w_[c];
    return (w_.has_point[letter_index(c)] ? v : v * o_.integer_unit) * unit_scale();
  }
  double ijk(char c) const { return linear_word(c); }

  std::uint32_t axis_mask() const;

  /// X and Y of a block's polar words (LinuxCNC, G17 only): @ the distance from the work origin,
  /// ^ the angle from +X [deg]; a missing one keeps the current point's; in G91 both add to the
  /// current point's. Nothing where the block has neither.
  std::optional<std::pair<double, double>> polar_xy(const AxisVector& from) const;

  std::uint32_t first_axis_offset() const;

  // ---- work frames and tool length (work_frames.cpp) ----
  AxisVector origin() const;
  AxisVector to_machine(const AxisVector& work) const;
  /// After the origin changed: the tool stays where it is in the machine.
  void reframe(const AxisVector& machine) {
    const AxisVector o = origin();
    for (int i = 0; i < kAxisCount; ++i) pos_[i] = machine[i] - o[i];
  }
  void select_work_offset(int index);

  /// The Z offset of tool `number` in the tool table; a tool the table lacks is an error, as in
  /// LinuxCNC (without a table every tool's offset is 0: the machine file's tool length holds).
  double tool_length(int number, std::uint32_t at) const;

  std::uint16_t current_frame();

  // ---- the moves made (resolve.cpp) ----
  Move base_move(const Block& b, MoveKind kind);

  void append(const Move& mv) {
    if (tp_.moves.size() >= o_.max_moves) throw TooManyMoves{};
    tp_.moves.push_back(mv);
  }
  void push_move(const Block& b, MoveKind kind, const AxisVector& target);
  void push_rapid(const Block& b, const AxisVector& target) { push_move(b, MoveKind::kRapid, target); }
  void push_dwell(const Block& b, double seconds);

  const ResolveOptions& o_;
  Diagnostics d_;
  std::vector<Source> sources_;  // [0] the program, then the subroutine files it called
  const Program* p_ = nullptr;   // the file of the running block: sources_[src_]
  std::uint32_t src_ = 0;
  std::uint32_t pc_ = 0;  // the running block, in p_
  std::vector<CallFrame> stack_;
  std::vector<RepeatCount> repeats_;     // running repeat loops of the current call level
  std::uint32_t attribution_block_ = 0;  // the program's block that called into a subroutine file
  Toolpath tp_;
  BlockWords w_;
  std::uint32_t used_ = 0;  // letters the current block consumed
  std::optional<std::uint32_t> main_label_;
  std::unordered_map<int, std::uint32_t> labels_;
  std::unordered_map<int, double> params_;
  StraightCode straight_;
  std::vector<StraightWord> straight_words_;  // of the block gathered last
  bool straight_literal_ = true;              // its words are all literal, none vacant, no assignment
  std::vector<std::uint32_t> runs_;           // per block of the program: how often it ran
  std::optional<std::pair<std::uint32_t, std::uint32_t>> return_to_;  // M99 P: the sequence number, P's offset
  bool macro_b_ = false;  // the program uses macro B (statements, or a G65 call has run)
  // Named parameters of every source by one id (a global one is shared between files).
  std::unordered_map<std::string, std::uint32_t> named_ids_;
  std::vector<double> named_;
  std::vector<bool> named_set_;
  std::vector<Predefined> named_kind_;
  detail::ModalState modal_;
  std::optional<double> cycle_r_, cycle_bottom_, cycle_q_, cycle_dwell_s_;  // [mm], [s]
  std::optional<double> cycle_start_height_;                                // [mm] before the run of cycles

  const KinematicCode* kinematic_code(int m) const;
  int length_offset_ = 0;
  int spindle_ = 5;           // M3 clockwise, M4 counterclockwise, M5 stopped
  double tool_offset_z_ = 0;  // [mm] the active G43 shifts Z by (ResolveOptions::tool_offset_sign)
  double spindle_tool_mm_ = std::numeric_limits<double>::quiet_NaN();  // the table's length of tool_ (NaN: none)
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

}  // namespace ndcomp::nc::detail
