#pragma once
/// The resolver runs a parsed Program as the controller would (modal state, parameters,
/// subprograms) and produces its Toolpath.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ndcomp/core/diagnostic.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/toolpath.hpp"

namespace ndcomp::nc {

/// An M code that switches the kinematic mode: RTCP on (X Y Z program the tool tip, the
/// controller's tool-tip kinematics) or off (X Y Z are the machine's axes). Controllers differ
/// (LinuxCNC's switchable kinematics M428/M429, Heidenhain's M128/M129, a post's own): a
/// machine file's `[dialect]` table adds its own; a mode is never guessed from an unknown code.
struct KinematicCode {
  int m = 0;
  bool rtcp = false;
};

/// LinuxCNC's switchable kinematics, as its five-axis sim configurations remap them: M428 the
/// tool-tip kinematics (kinstype 1), M429 identity kinematics (kinstype 0, the mode at start).
inline const std::vector<KinematicCode> kLinuxCncKinematicCodes{{428, true}, {429, false}};

/// One tool of a tool table: its number and its length offset along Z [mm].
struct ToolEntry {
  int number = 0;
  double z_offset_mm = 0;
};

struct ResolveOptions {
  /// The M codes that switch RTCP on and off (later entries win for the same code).
  std::vector<KinematicCode> kinematic_codes = kLinuxCncKinematicCodes;
  /// An integer coordinate (no decimal point) is this many mm (inch under G20): 1 for
  /// controllers that read mm, 0.001 for those that read least increments (`--integer-units`).
  double integer_unit = 1.0;
  /// Canned cycles return to R (G99) until the program says G98, as LinuxCNC starts; false: to
  /// the starting height (G98), as Fanuc and HNC-8 controllers start (`--g98-at-start`).
  bool g99_at_start = true;
  /// The way G43's length offset shifts the Z axis: +1 where a growing Z takes the tool away
  /// from the part (ISO 841, LinuxCNC), -1 where the machine's chain has it take the tool in
  /// (kin::Machine::z_away_sign): a longer tool is always kept clear.
  double tool_offset_sign = 1;
  /// Skip `/` blocks (block-delete switch on), as LinuxCNC and most controllers default.
  bool block_delete = true;
  /// An arc's end radius may differ from its start radius by this much [mm] in G21 (the arc is
  /// then a spiral) ... (LinuxCNC's CENTER_ARC_RADIUS_TOLERANCE_MM, 2 sqrt(2) x 0.01 mm)
  double arc_radius_tolerance_mm = 0.028284271247461905;
  /// ... and by this much [inch] in G20 (LinuxCNC: 2 sqrt(2) x 0.001 in) ...
  double arc_radius_tolerance_inch = 0.0028284271247461905;
  /// ... or by this fraction of the radius, whichever is larger.
  double arc_radius_tolerance_rel = 0.001;
  int max_subprogram_depth = 16;
  /// o-word calls nested at most this deep (LinuxCNC: 10 call levels, the program's own one).
  int max_oword_depth = 9;
  /// Folders searched for the file `name.ngc` of an `o<name> call` that the program does not
  /// define (LinuxCNC's SUBROUTINE_PATH), in order; then the program's own folder.
  std::vector<std::string> subroutine_path;
  /// The tool table G43 H reads (LinuxCNC's): the active offset shifts where G53, G28 and G30
  /// moves end in the program's frame. Empty: every offset 0.
  std::vector<ToolEntry> tool_table;
  /// Bound on executed blocks, against M98 loops that never end.
  std::size_t max_executed_blocks = 100'000'000;
  /// Bound on the moves a program may expand to (subprogram repeats, canned-cycle pecks): the
  /// program is refused, at the outermost call (or the block) that exceeds it, before the
  /// expansion outgrows memory (a move takes 72 bytes). `--max-moves` sets it.
  std::size_t max_moves = 10'000'000;
  std::size_t max_errors = 20;
  /// Also write the program as it runs, as straight code (ResolveResult::straight_code).
  bool straight_code = false;
  /// Called every 65536 executed blocks with the block index reached and the program's blocks.
  std::function<void(std::size_t, std::size_t)> progress;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// A program as it ran, written out block by block in the order the blocks ran: loops and
/// subprogram calls (M98, G65, o-word calls, subroutine files) unrolled, control lines and
/// assignments gone, every computed value written as a number; a block of literal words alone
/// keeps its text byte for byte. It runs as the program does.
struct StraightCode {
  std::string text;
  std::size_t blocks = 0;        ///< blocks written
  std::size_t control_runs = 0;  ///< control lines, calls and returns run (gone from the text)
  /// The program's lines that ran more than once, as ranges ("12-18, 25"); their largest count.
  std::string repeated_lines;
  std::size_t most_runs = 0;
  std::size_t from_other_files = 0;  ///< blocks written from subroutine files
};

struct ResolveResult {
  Toolpath toolpath;
  std::vector<Diagnostic> diagnostics;
  StraightCode straight_code;  ///< ResolveOptions::straight_code only
  [[nodiscard]] bool ok() const;
};

/// Resolves `program`. Bad semantics (modal conflicts, inconsistent arcs, G93 without F,
/// unsupported codes) are diagnostics with line and column, never exceptions.
ResolveResult resolve(const Program& program, const ResolveOptions& options = {});

}  // namespace ndcomp::nc
