#pragma once
/// The syntax of an NC program: its source text, the blocks (one per line), the words of each
/// block with their source spans, `#` assignments and `[ ]` expressions. Semantics (modes,
/// positions) come later, from the resolver.
///
/// Storage is flat (one vector each for blocks, words, assignments and expression nodes) so a
/// program of millions of blocks costs a few times its file size, not one heap block per word.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ndcomp/core/diagnostic.hpp"

namespace ndcomp::nc {

inline constexpr std::uint32_t kNone = 0xffffffffu;

/// Expression node kinds. Binary nodes use lhs and rhs, unary nodes lhs only.
enum class ExprOp : std::uint8_t {
  kNumber,     ///< literal `number`
  kParameter,  ///< `#lhs`: numbered parameter whose number is the value of node lhs
  kNamed,      ///< `#<name>`: named parameter, `name` indexes Program::names
  kNegate,
  kAdd,
  kSubtract,
  kMultiply,
  kDivide,
  kModulo,
  kPower,
  kEqual,
  kNotEqual,
  kGreater,
  kGreaterEqual,
  kLess,
  kLessEqual,
  kAnd,
  kOr,
  kXor,
  kFunction,  ///< `func[lhs]`
  kAtan2,     ///< `ATAN[lhs]/[rhs]`
};

/// Functions of `[ ]` expressions; trigonometry in degrees, as on the controller.
/// EXISTS[#<name>] (LinuxCNC) is 1 where the named parameter is set, EXISTS[#n] where n is a
/// parameter number of LinuxCNC's (1..5602); 0 elsewhere.
enum class Function : std::uint8_t {
  kAbs,
  kAcos,
  kAsin,
  kAtan,
  kCos,
  kExp,
  kFix,
  kFup,
  kLn,
  kRound,
  kSin,
  kSqrt,
  kTan,
  kExists
};

struct ExprNode {
  double number = 0;
  std::uint32_t lhs = kNone;
  std::uint32_t rhs = kNone;
  std::uint32_t offset = 0;  ///< byte offset in the source, for diagnostics
  std::uint32_t name = kNone;
  ExprOp op = ExprOp::kNumber;
  Function function = Function::kAbs;
};

/// One word: a letter and its value. A literal keeps its value; a computed value
/// (`X[#1+2]`, `X#3`) keeps the root of its expression (expr()). The letter '#' marks a
/// parameter assignment; then expr() indexes Program::assignments. 16 bytes: a program of
/// millions of blocks holds several words per block.
struct Word {
  double value = 0;          ///< the literal, or the expression index when computed
  std::uint32_t offset = 0;  ///< byte offset of the letter in the source
  std::uint16_t length = 0;  ///< bytes from the letter to the end of the value
  char letter = 0;           ///< upper case; '@' '^' LinuxCNC's polar words
  std::uint8_t flags = 0;    ///< kComputed, kDecimalPoint

  static constexpr std::uint8_t kComputed = 1;
  static constexpr std::uint8_t kDecimalPoint = 2;  ///< a literal written with a '.'

  [[nodiscard]] bool is_literal() const { return !(flags & kComputed); }
  /// A computed value, or a literal with a decimal point: not in least increments.
  [[nodiscard]] bool has_point() const { return flags & (kComputed | kDecimalPoint); }
  [[nodiscard]] std::uint32_t expr() const { return static_cast<std::uint32_t>(value); }
  void set_expr(std::uint32_t index) {
    value = index;
    flags = kComputed;
  }
};
static_assert(sizeof(Word) == 16);

/// `#target = value`.
struct Assignment {
  std::uint32_t target = kNone;  ///< expression node that names the parameter (kParameter/kNamed)
  std::uint32_t value = kNone;   ///< expression node of the value
};

enum BlockFlags : std::uint8_t {
  kBlockDelete = 1,  ///< starts with `/`
  kPercentLine = 2,  ///< a `%` line (tape marker or HNC `%NNNN` program header)
  kHasComment = 4,
  kProgramLabel = 8,  ///< starts a program: `O1234` or `%1234`; the number is word 'O'
  kTrailer = 16,      ///< after the closing `%` of a tape: not part of the program
  /// A control-flow line: a LinuxCNC o-word line (`o100 if [...]`) or a macro B statement
  /// (`IF [...] GOTO 10`, `WHILE [...] DO1`): its Control in Program::controls.
  kControl = 32,
  /// After the program's end (M2/M30 outside any o-word structure) up to the next program
  /// label: text the controller never reads (LinuxCNC), kept byte for byte, not parsed.
  kAfterEnd = 64,
};

/// The keyword of a control-flow line: LinuxCNC's o-words, Fanuc's macro B statements and the
/// block forms HNC-style controllers write (`IF [..]` / `ELSE` / `ENDIF`, `WHILE [..]` / `ENDW`:
/// kIf, kElse, kEndIf, kWhile, kEndWhile without a label).
enum class ControlKind : std::uint8_t {
  kSub,
  kEndSub,
  kCall,
  kReturn,  // subroutines
  kIf,
  kElseIf,
  kElse,
  kEndIf,  // conditionals
  kWhile,
  kEndWhile,
  kDo,
  kRepeat,
  kEndRepeat,
  kBreak,
  kContinue,  // loops (`while` also ends a `do`)
  kGoto,      ///< `GOTO n`: to the block numbered Nn of the same program (n in label_expr)
  kIfGoto,    ///< `IF [c] GOTO n`
  kIfThen,    ///< `IF [c] THEN #i = ..`: the assignment is the block's '#' word
  kWhileDo,   ///< `WHILE [c] DO m`: a loop up to its `END m`
  kDoLoop,    ///< `DO m` without WHILE: a loop without end but a GOTO out of it
  kEndLoop,   ///< `END m`
};

/// One control-flow line: `o<label> keyword [arg] [arg] ...`, or a macro B statement (no label;
/// its condition the one argument). Which lines belong together (an `if` and its `endif`) is
/// the linker's to find: it depends on the nesting, not on the line.
struct Control {
  std::uint32_t block = 0;           ///< index into Program::blocks
  std::uint32_t offset = 0;          ///< byte offset of the `o`, or of the macro keyword
  std::uint32_t keyword = 0;         ///< byte offset of the keyword
  std::uint32_t label = kNone;       ///< index into Program::labels; kNone for `o[expr]` and macro B
  std::uint32_t label_expr = kNone;  ///< `o[expr] call`: the number; GOTO: the sequence number
  std::uint32_t first_arg = 0;       ///< into Program::control_args: the roots of the `[ ]` arguments
  std::uint32_t arg_count = 0;
  ControlKind kind = ControlKind::kSub;
  std::uint8_t loop = 0;  ///< DO m / END m: m (1..3)
  bool macro = false;     ///< a macro B statement or an HNC block form, not an o-word line
};

/// One line of the source. `offset`/`length` span its text without the line terminator.
struct Block {
  std::uint32_t offset = 0;
  std::uint32_t length = 0;
  std::uint32_t line = 0;        ///< 1-based
  std::uint32_t first_word = 0;  ///< index into Program::words
  std::uint16_t word_count = 0;
  std::uint8_t flags = 0;
};

/// A parsed program. Owns its source text; spans index into it.
struct Program {
  std::string file;    ///< as given by the caller, used in diagnostics
  std::string source;  ///< the whole file, byte for byte
  std::vector<Block> blocks;
  std::vector<Word> words;
  std::vector<Assignment> assignments;
  std::vector<ExprNode> exprs;
  std::vector<std::string> names;  ///< named parameters, lower case without `<>`
  std::vector<Control> controls;   ///< o-word lines in source order
  std::vector<std::uint32_t> control_args;
  /// o-word labels: a number as written without leading zeros ("100" for o0100), a name lower
  /// case without spaces ("probe" for o<Probe>), as LinuxCNC matches them.
  std::vector<std::string> labels;

  [[nodiscard]] std::string_view text(const Block& b) const {
    return std::string_view(source).substr(b.offset, b.length);
  }
  [[nodiscard]] std::string_view text(const Word& w) const {
    return std::string_view(source).substr(w.offset, w.length);
  }
  /// Words of block `b` in source order.
  [[nodiscard]] const Word* begin_words(const Block& b) const { return words.data() + b.first_word; }
  [[nodiscard]] const Word* end_words(const Block& b) const { return words.data() + b.first_word + b.word_count; }
  /// The first word of block `b` with `letter`; nullptr where it has none.
  [[nodiscard]] const Word* find_word(const Block& b, char letter) const {
    for (const Word* w = begin_words(b); w != end_words(b); ++w) {
      if (w->letter == letter) return w;
    }
    return nullptr;
  }
  /// Location of a byte offset inside block b.
  [[nodiscard]] SourceLocation location(const Block& b, std::uint32_t offset) const {
    return {b.line, offset - b.offset + 1};
  }
};

/// Options of the parser.
struct ParseOptions {
  std::size_t max_errors = 20;
  /// Called every 65536 lines with the bytes parsed so far and the source's size.
  std::function<void(std::size_t, std::size_t)> progress;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

struct ParseResult {
  Program program;
  std::vector<Diagnostic> diagnostics;
  [[nodiscard]] bool ok() const;
};

/// Parses NC text. Never throws on bad input: every problem becomes a diagnostic with its
/// line and column, and parsing resumes at the next block until max_errors.
ParseResult parse(std::string file, std::string source, const ParseOptions& options = {});

}  // namespace ndcomp::nc
