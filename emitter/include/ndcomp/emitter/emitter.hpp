#pragma once
/// Writes a Program back as NC text in its own dialect. Blocks that are not edited come out
/// byte-identical; an edited block changes only the values of the edited words, keeping word
/// order, spacing, block number, comments and the number style of the source (decimal places,
/// leading zero, trailing point, plus sign). Inserted blocks are marked with a comment.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/toolpath.hpp"

namespace ndcomp::emit {

/// A word value as the NC word must read: in the program's units and distance mode
/// (inch under G20, increments under G91, least increments under --integer-units).
struct WordValue {
  char letter = 0;
  double value = 0;
};

/// Edits to apply to a Program: changed word values and inserted blocks.
class ProgramEdit {
 public:
  /// Sets word `letter` of block `block` to `value`. A letter the block lacks is added, after
  /// the words that precede it in X Y Z A B C I J K R F order.
  void set(std::uint32_t block, char letter, double value);

  /// Inserts a block after `after_block`, written like `like_block` (its words, order and
  /// number style, without its block number and comments) with `values` replacing or adding
  /// words. Several insertions after one block come out in call order.
  void insert_after(std::uint32_t after_block, std::uint32_t like_block, std::vector<WordValue> values);

 private:
  friend std::string emit(const nc::Program&, const ProgramEdit&, const struct EmitOptions&);

  struct Change {
    std::uint32_t block;
    char letter;
    double value;
    std::uint32_t order;
  };
  struct Insert {
    std::uint32_t after_block;
    std::uint32_t like_block;
    std::vector<WordValue> values;
    std::uint32_t order;
  };
  std::vector<Change> changes_;
  std::vector<Insert> inserts_;
};

/// The comment that marks a block the emitter inserted (`ndcomp diff` recognises it).
inline constexpr const char* kInsertMarker = "(ndcomp: inserted)";

struct EmitOptions {
  /// Lines of the header comment (written as `(text)` after the program's opening `%`/O lines,
  /// parentheses in the text as brackets);
  /// none by default, so that an unedited program comes out byte-identical.
  std::vector<std::string> header;
  /// Edited values get at least this many decimals (the source's own count otherwise).
  int min_decimals = 0;
  /// Comment that marks an inserted block.
  std::string insert_marker = kInsertMarker;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// Number style of a literal word's text (e.g. "X-.500"): used to format edited values.
struct NumberStyle {
  int decimals = 4;
  bool point = true;         ///< has a decimal point ("10." or "10.5")
  bool leading_zero = true;  ///< "0.5" rather than ".5"
  bool plus = false;         ///< explicit "+"
};
NumberStyle number_style(std::string_view word_text);
std::string format_number(double value, const NumberStyle& style);

/// Number styles of a program's words as the emitter writes edited values: a replaced word's
/// own style, else (an added word, or one that was an expression) the style of the program's
/// first literal of that letter with a decimal point; at least `min_decimals` decimals.
class StyleBook {
 public:
  StyleBook(const nc::Program& p, int min_decimals = 0) : p_(p), min_decimals_(min_decimals) {}
  /// Style of a value of `letter` replacing `source_word` (nullptr: added to a block).
  NumberStyle of(const nc::Word* source_word, char letter);
  /// Style of a value of `letter` set in block `block`, or in a block inserted like it.
  NumberStyle in_block(std::uint32_t block, char letter);

 private:
  const nc::Program& p_;
  int min_decimals_ = 0;
  std::array<bool, 26> done_{};
  std::array<NumberStyle, 26> style_{};
};

/// `value` as it reads back once written in `style` (rounded to its decimals).
double written_value(double value, const NumberStyle& style);

/// The word that takes axis `axis` (X Y Z A B C = 0..5) of `move` to `target` [mm | rad, in the
/// move's work frame] as its block reads it: in inch under G20, degrees for A B C, the increment
/// from `start` (where the piece before ends) under G91.
WordValue axis_word(const nc::Move& move, int axis, double target, double start);

/// Where that word, written in `style`, takes the axis [mm | rad]: `target` rounded as written.
double written_target(const nc::Move& move, int axis, double target, double start, const NumberStyle& style);

/// The F word of an inverse-time (G93) feed of `per_second` blocks per second: per minute.
WordValue inverse_time_word(double per_second);
/// That feed as its word written in `style` gives it [1/s].
double written_inverse_time(double per_second, const NumberStyle& style);

/// Which moves of the program's toolpath can be given axis words of their own: those whose
/// block makes that one move and no other (a block run twice, by a subprogram or a loop, or
/// making several moves, a canned cycle, has one text for all of them), a line or a rapid (an
/// arc's start would leave its circle), without polar words (LinuxCNC takes no X or Y beside
/// @ and ^), and under G91 only in the work frame of the move before (its increments count
/// from that move's end).
std::vector<std::uint8_t> editable_moves(const nc::Program& program, const nc::Toolpath& toolpath);

/// Whether a copy of the block moves the tool and does nothing else: only axis words, F, and
/// G codes of motion, plane, units, feed and distance mode, work offset and path control
/// without a P. An inserted block is written as a copy of the block it comes before: an M, S,
/// T, a dwell or an offset change would be done twice.
bool copy_only_moves(const nc::Program& program, const nc::Block& block);

/// The program's text with `edit` applied.
std::string emit(const nc::Program& program, const ProgramEdit& edit, const EmitOptions& options = {});

}  // namespace ndcomp::emit
