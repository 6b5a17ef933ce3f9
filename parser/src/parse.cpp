// Lexer and parser: NC text -> Program (blocks, words, expressions), with source spans.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "ndcomp/core/memory.hpp"
#include "ndcomp/core/options.hpp"
#include "ndcomp/core/text.hpp"
#include "ndcomp/parser/program.hpp"

namespace ndcomp::nc {
namespace {

constexpr int kMaxExpressionDepth = 64;  // deeper nesting is hostile input, not a program

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_alpha(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); }
char upper(char c) { return (c >= 'a' && c <= 'z') ? static_cast<char>(c - 'a' + 'A') : c; }

std::string describe_byte(char c) {
  const auto u = static_cast<unsigned char>(c);
  if (u >= 0x21 && u < 0x7f) return fmt::format("'{}'", c);
  return fmt::format("byte 0x{:02X}", u);
}

struct NamedOp {
  std::string_view name;
  ExprOp op;
  int precedence;
};
// Binary operators, LinuxCNC / Fanuc macro B precedence: ** > * / MOD > + - > relations > logic.
constexpr std::array<NamedOp, 10> kWordOps{{{"MOD", ExprOp::kModulo, 4},
                                            {"EQ", ExprOp::kEqual, 2},
                                            {"NE", ExprOp::kNotEqual, 2},
                                            {"GT", ExprOp::kGreater, 2},
                                            {"GE", ExprOp::kGreaterEqual, 2},
                                            {"LT", ExprOp::kLess, 2},
                                            {"LE", ExprOp::kLessEqual, 2},
                                            {"AND", ExprOp::kAnd, 1},
                                            {"OR", ExprOp::kOr, 1},
                                            {"XOR", ExprOp::kXor, 1}}};

struct NamedFunction {
  std::string_view name;
  Function function;
};
constexpr std::array<NamedFunction, 14> kFunctions{{{"ABS", Function::kAbs},
                                                    {"ACOS", Function::kAcos},
                                                    {"ASIN", Function::kAsin},
                                                    {"ATAN", Function::kAtan},
                                                    {"COS", Function::kCos},
                                                    {"EXISTS", Function::kExists},
                                                    {"EXP", Function::kExp},
                                                    {"FIX", Function::kFix},
                                                    {"FUP", Function::kFup},
                                                    {"LN", Function::kLn},
                                                    {"ROUND", Function::kRound},
                                                    {"SIN", Function::kSin},
                                                    {"SQRT", Function::kSqrt},
                                                    {"TAN", Function::kTan}}};

// The keywords that start a macro B statement (Fanuc) or an HNC block form.
constexpr std::array<std::string_view, 8> kMacroKeywords{"IF", "GOTO", "WHILE", "DO", "END", "ELSE", "ENDIF", "ENDW"};
// o-word keywords written without their o-word: recognised to refuse clearly.
constexpr std::array<std::string_view, 10> kOwordOnlyKeywords{"SUB",      "ENDSUB", "CALL",      "RETURN", "ELSEIF",
                                                              "ENDWHILE", "REPEAT", "ENDREPEAT", "BREAK",  "CONTINUE"};
// Fanuc's DO-loop identification numbers.
constexpr int kMacroLoopIds = 3;

struct ControlKeyword {
  std::string_view name;
  ControlKind kind;
  std::uint32_t least_args, most_args;  // `[ ]` arguments it takes
};
// LinuxCNC's o-word keywords; a call passes at most 30 arguments (#1..#30).
constexpr std::array<ControlKeyword, 15> kControlWords{{{"SUB", ControlKind::kSub, 0, 0},
                                                        {"ENDSUB", ControlKind::kEndSub, 0, 1},
                                                        {"CALL", ControlKind::kCall, 0, 30},
                                                        {"RETURN", ControlKind::kReturn, 0, 1},
                                                        {"IF", ControlKind::kIf, 1, 1},
                                                        {"ELSEIF", ControlKind::kElseIf, 1, 1},
                                                        {"ELSE", ControlKind::kElse, 0, 0},
                                                        {"ENDIF", ControlKind::kEndIf, 0, 0},
                                                        {"WHILE", ControlKind::kWhile, 1, 1},
                                                        {"ENDWHILE", ControlKind::kEndWhile, 0, 0},
                                                        {"DO", ControlKind::kDo, 0, 0},
                                                        {"REPEAT", ControlKind::kRepeat, 1, 1},
                                                        {"ENDREPEAT", ControlKind::kEndRepeat, 0, 0},
                                                        {"BREAK", ControlKind::kBreak, 0, 0},
                                                        {"CONTINUE", ControlKind::kContinue, 0, 0}}};

/// Thrown inside one line to abandon it; caught per line. Never escapes parse().
struct LineError {
  std::uint32_t offset;
  std::string message;
};

class Parser {
 public:
  Parser(Program& program, Diagnostics& diagnostics, const ParseOptions& options)
      : p_(program), d_(diagnostics), src_(program.source), progress_(options.progress) {}

  void run() {
    if (src_.size() > std::numeric_limits<std::uint32_t>::max() - 1) {
      d_.error({}, fmt::format("file of {} bytes is larger than the 4 GiB ndcomp reads", src_.size()));
      return;
    }
    reserve();
    bool tape = false;     // the program began with a bare '%'
    bool trailer = false;  // past the closing '%'
    bool seen_content = false;
    bool after_end = false;  // past an M2/M30 that ends the program
    std::uint32_t line = 0;
    std::size_t pos = src_.starts_with(kUtf8Bom) ? kUtf8Bom.size() : 0;  // an editor's mark, kept
    // Lines end in LF or CR LF; a file without any LF ends them in CR (classic Mac OS).
    const char line_end = src_.find('\n') == std::string::npos && src_.find('\r') != std::string::npos ? '\r' : '\n';
    while (pos < src_.size() && !d_.saturated()) {
      const char* nl = static_cast<const char*>(std::memchr(src_.data() + pos, line_end, src_.size() - pos));
      const std::size_t eol = nl ? static_cast<std::size_t>(nl - src_.data()) : src_.size();
      std::size_t end = eol;
      if (line_end == '\n' && end > pos && src_[end - 1] == '\r') --end;
      Block block;
      block.offset = static_cast<std::uint32_t>(pos);
      block.length = static_cast<std::uint32_t>(end - pos);
      block.line = ++line;
      if (progress_ && line % 65536 == 0) progress_(pos, src_.size());
      block.first_word = static_cast<std::uint32_t>(p_.words.size());
      if (trailer) {
        block.flags = kTrailer;
      } else if (after_end && !starts_program(block)) {
        block.flags = kAfterEnd;
      } else {
        parse_block(block);
        // A program label, or a subroutine definition (called before it is reached), is read.
        const bool starts =
            (block.flags & kProgramLabel) || ((block.flags & kControl) && p_.controls.back().kind == ControlKind::kSub);
        after_end = !starts && (after_end || ends_program(block));
        if (block.flags & kPercentLine) {
          const bool bare = !(block.flags & kProgramLabel);
          if (bare && !seen_content)
            tape = true;
          else if (bare && tape)
            trailer = true;
        }
        if (block.word_count > 0 || (block.flags & kPercentLine)) seen_content = true;
      }
      p_.blocks.push_back(block);
      pos = eol + 1;
    }
  }

 private:
  void reserve() {
    // One pass of memchr is cheap next to parsing and avoids vector regrowth (and its 2x peak).
    std::size_t lines = 1;
    for (const char* q = src_.data();
         (q = static_cast<const char*>(std::memchr(q, '\n', src_.data() + src_.size() - q))); ++q) {
      ++lines;
    }
    reserve_huge(p_.blocks, lines);
    reserve_huge(p_.words, lines * 6);
  }

  // A line that may start a program: `%...` or `O` and a number.
  bool starts_program(const Block& block) const {
    std::uint32_t q = block.offset;
    const std::uint32_t end = block.offset + block.length;
    while (q < end && is_space(src_[q])) ++q;
    if (q < end && src_[q] == '%') return true;
    if (q >= end || upper(src_[q]) != 'O') return false;
    for (++q; q < end && is_space(src_[q]); ++q) {
    }
    return q < end && is_digit(src_[q]);
  }

  // M2 or M30 outside every o-word structure: nothing after it runs. Not in a program with
  // macro B statements before it: a GOTO may jump past the M30 (Fanuc reads the program to its
  // end; `M30` / `N900 #3000=1 (NO VALUE)` is a macro's common error exit).
  bool ends_program(const Block& block) const {
    if ((block.flags & kBlockDelete) || !open_controls_.empty() || macro_seen_) return false;
    for (const Word* w = p_.begin_words(block); w != p_.end_words(block); ++w) {
      if (w->letter == 'M' && w->is_literal() && (w->value == 2 || w->value == 30)) return true;
    }
    return false;
  }

  // The o-word structures open after `c` (the linker checks that they nest; here it only
  // matters whether one is open).
  void track_nesting(const Control& c) {
    switch (c.kind) {
      case ControlKind::kSub:
      case ControlKind::kIf:
      case ControlKind::kDo:
      case ControlKind::kRepeat:
      case ControlKind::kWhileDo:
      case ControlKind::kDoLoop:
        open_controls_.push_back(c);
        return;
      case ControlKind::kWhile:
        if (!open_controls_.empty() && open_controls_.back().kind == ControlKind::kDo &&
            open_controls_.back().label == c.label) {
          open_controls_.pop_back();
        } else {
          open_controls_.push_back(c);
        }
        return;
      case ControlKind::kEndSub:
      case ControlKind::kEndIf:
      case ControlKind::kEndWhile:
      case ControlKind::kEndRepeat:
      case ControlKind::kEndLoop:
        if (!open_controls_.empty()) open_controls_.pop_back();
        return;
      default:
        return;
    }
  }

  void parse_block(Block& block) {
    pos_ = block.offset;
    end_ = block.offset + block.length;
    const auto words_before = p_.words.size();
    const auto exprs_before = p_.exprs.size();
    const auto assigns_before = p_.assignments.size();
    const auto controls_before = p_.controls.size();
    const auto control_args_before = p_.control_args.size();
    try {
      parse_items(block);
      const std::size_t count = p_.words.size() - block.first_word;
      if (count > std::numeric_limits<std::uint16_t>::max()) {
        throw LineError{block.offset, fmt::format("block has {} words; at most 65535", count)};
      }
      block.word_count = static_cast<std::uint16_t>(count);
    } catch (const LineError& e) {
      d_.error(p_.location(block, e.offset), e.message);
      p_.words.resize(words_before);
      p_.exprs.resize(exprs_before);
      p_.assignments.resize(assigns_before);
      p_.controls.resize(controls_before);
      p_.control_args.resize(control_args_before);
      block.flags &= static_cast<std::uint8_t>(~kControl);
      block.word_count = 0;
    }
  }

  void parse_items(Block& block) {
    skip_space();
    if (pos_ < end_ && src_[pos_] == '/') {
      block.flags |= kBlockDelete;
      ++pos_;
      skip_space();
    }
    if (pos_ < end_ && src_[pos_] == '%') {
      parse_percent(block);
      return;
    }
    bool first = true;     // no word yet
    bool numbered = true;  // no word yet but a sequence number: a macro statement may follow
    while (true) {
      skip_space();
      if (pos_ >= end_) return;
      const char c = src_[pos_];
      if (c == '(') {
        skip_paren_comment();
        block.flags |= kHasComment;
        continue;
      }
      if (c == ';') {
        check_comment_bytes(pos_, end_);
        block.flags |= kHasComment;
        pos_ = end_;
        return;
      }
      if (c == '#') {
        parse_assignment();
        first = numbered = false;
        continue;
      }
      // A keyword has two letters at least: a word's letter and its value are not one.
      if (numbered && is_alpha(c) && pos_ + 1 < end_ && is_alpha(src_[pos_ + 1]) && is_macro_keyword(peek_letters())) {
        parse_macro(block);
        return;
      }
      if (is_alpha(c) || c == '@' || c == '^') {  // @ ^: LinuxCNC's polar distance and angle
        numbered = numbered && upper(c) == 'N';
        parse_word(block, first);
        first = false;
        continue;
      }
      if (c == '\0') throw LineError{pos_, "NUL byte in NC text"};
      throw LineError{pos_, fmt::format("unexpected {} where a word was expected", describe_byte(c))};
    }
  }

  void parse_percent(Block& block) {
    block.flags |= kPercentLine;
    const std::uint32_t at = pos_;
    ++pos_;
    skip_space();
    if (pos_ < end_ && is_digit(src_[pos_])) {
      Word w;
      w.letter = 'O';
      w.offset = at;
      w.value = parse_plain_number();
      w.length = static_cast<std::uint16_t>(pos_ - at);
      p_.words.push_back(w);
      block.flags |= kProgramLabel;
    }
    comments_to_end(block, [](const std::string& byte) {
      return fmt::format("unexpected {} after '%'; a '%' line holds only a program number and comments", byte);
    });
  }

  // Comments up to the end of the line; anything else is an error, `refusal` of what it is.
  template <class Refusal>
  void comments_to_end(Block& block, const Refusal& refusal) {
    for (skip_space(); pos_ < end_; skip_space()) {
      if (src_[pos_] == '(') {
        skip_paren_comment();
        block.flags |= kHasComment;
      } else if (src_[pos_] == ';') {
        check_comment_bytes(pos_, end_);
        block.flags |= kHasComment;
        pos_ = end_;
      } else {
        throw LineError{pos_, refusal(describe_byte(src_[pos_]))};
      }
    }
  }

  void parse_word(Block& block, bool first) {
    const std::uint32_t at = pos_;
    const char letter = upper(src_[pos_]);
    // A run of letters is a keyword (IF, GOTO, ...), never a word: refuse it by name.
    if (pos_ + 1 < end_ && is_alpha(src_[pos_ + 1])) refuse_keyword(at);
    ++pos_;
    Word w;
    w.letter = letter;
    w.offset = at;
    if (letter == 'O') {
      skip_space();
      const bool named = pos_ < end_ && (src_[pos_] == '<' || src_[pos_] == '[' || src_[pos_] == '#');
      if (!named) w.value = parse_plain_number();
      skip_space();
      if (named || (pos_ < end_ && is_alpha(src_[pos_]))) {
        if (!first) throw LineError{at, "an o-word must start its block"};
        parse_control(block, at, named ? std::optional<double>{} : w.value);
        return;
      }
      if (!first) throw LineError{at, "an O program number must start its block"};
      block.flags |= kProgramLabel;
    } else {
      parse_value(w);
    }
    const std::uint32_t length = pos_ - at;
    if (length > std::numeric_limits<std::uint16_t>::max()) {
      throw LineError{at, fmt::format("word of {} bytes; at most 65535", length)};
    }
    w.length = static_cast<std::uint16_t>(length);
    p_.words.push_back(w);
  }

  // `o<label> keyword [arg] ...` after the `o` at `at`; `number` is the label's number, or
  // empty where the label is `<name>` or `[expr]` (pos_ is then at it).
  void parse_control(Block& block, std::uint32_t at, std::optional<double> number) {
    Control c;
    c.block = static_cast<std::uint32_t>(p_.blocks.size());  // the block is pushed after parsing
    c.offset = at;
    if (number) {
      if (*number != std::floor(*number) || *number > 99999999) {
        throw LineError{at, fmt::format("o-word number {} is not a whole number from 0 to 99999999", *number)};
      }
      c.label = label_index(fmt::format("{}", static_cast<long long>(*number)));
    } else if (src_[pos_] == '<') {
      c.label = label_index(read_name(at, "o-word"));
    } else {
      c.label_expr = parse_primary(0);  // `o[expr]` or `o#<name>`
    }
    skip_space();
    c.keyword = pos_;
    // LinuxCNC reads a line without its spaces: `else if` is `elseif`.
    std::string kw;
    for (; pos_ < end_ && (is_alpha(src_[pos_]) || is_space(src_[pos_])); ++pos_) {
      if (is_alpha(src_[pos_])) kw += upper(src_[pos_]);
    }
    const ControlKeyword* k = nullptr;
    for (const auto& candidate : kControlWords) k = candidate.name == kw ? &candidate : k;
    if (!k) {
      throw LineError{c.keyword, kw.empty() ? "an o-word needs a keyword (sub, call, if, while, ...)"
                                            : fmt::format("unknown o-word keyword '{}'", kw)};
    }
    c.kind = k->kind;
    if (c.label == kNone && c.kind != ControlKind::kCall) {
      throw LineError{at, "a computed o-word number (o[...]) is allowed only on call"};
    }
    c.first_arg = static_cast<std::uint32_t>(p_.control_args.size());
    while (true) {
      skip_space();
      if (pos_ >= end_) break;
      if (src_[pos_] == '(') {
        skip_paren_comment();
        block.flags |= kHasComment;
        continue;
      }
      if (src_[pos_] == ';') {
        check_comment_bytes(pos_, end_);
        block.flags |= kHasComment;
        pos_ = end_;
        break;
      }
      if (src_[pos_] != '[') {
        throw LineError{pos_, fmt::format("unexpected {} after o-word {}; its arguments are "
                                          "expressions in [ ]",
                                          describe_byte(src_[pos_]), kw)};
      }
      if (c.arg_count == k->most_args) {
        throw LineError{
            pos_, fmt::format("o-word {} takes at most {} argument{}", kw, k->most_args, k->most_args == 1 ? "" : "s")};
      }
      p_.control_args.push_back(parse_primary(0));
      ++c.arg_count;
    }
    if (c.arg_count < k->least_args) {
      throw LineError{c.keyword, fmt::format("o-word {} needs its condition or count in [ ]", kw)};
    }
    block.flags |= kControl;
    p_.controls.push_back(c);
    track_nesting(c);
  }

  std::uint32_t label_index(const std::string& label) {
    const auto it = std::find(p_.labels.begin(), p_.labels.end(), label);
    if (it != p_.labels.end()) return static_cast<std::uint32_t>(it - p_.labels.begin());
    p_.labels.push_back(label);
    return static_cast<std::uint32_t>(p_.labels.size() - 1);
  }

  // `<name>` at pos_: lower case, spaces and tabs removed, as LinuxCNC reads names.
  std::string read_name(std::uint32_t at, const char* what) {
    const auto close = src_.find('>', pos_);
    if (close == std::string_view::npos || close >= end_) {
      throw LineError{at, fmt::format("{} name without closing '>'", what)};
    }
    std::string name;
    for (auto q = pos_ + 1; q < close; ++q) {
      if (!is_space(src_[q])) name += static_cast<char>(std::tolower(static_cast<unsigned char>(src_[q])));
    }
    if (name.empty()) throw LineError{at, fmt::format("{} name '<>' is empty", what)};
    pos_ = static_cast<std::uint32_t>(close + 1);
    return name;
  }

  [[noreturn]] void refuse_keyword(std::uint32_t at) {
    const std::string kw = peek_letters();
    if (is_macro_keyword(kw)) {
      throw LineError{at,
                      fmt::format("{} starts a macro statement: only a sequence number (N) may come before it", kw)};
    }
    if (kw == "THEN") throw LineError{at, "THEN without IF [..] before it"};
    for (auto k : kOwordOnlyKeywords) {
      if (kw == k)
        throw LineError{at, fmt::format("{} is an o-word keyword: write it after its o-word (o100 {})", kw, kw)};
    }
    throw LineError{at, fmt::format("unknown word '{}'; words are one letter and a value", kw)};
  }

  static bool is_macro_keyword(const std::string& kw) {
    return std::find(kMacroKeywords.begin(), kMacroKeywords.end(), kw) != kMacroKeywords.end();
  }

  // A macro B statement or an HNC block form, its keyword at pos_ (only N words before it):
  //   GOTO n | IF [c] GOTO n | IF [c] THEN #i = e | WHILE [c] DO m | DO m | END m   (Fanuc)
  //   IF [c] | ELSE | ENDIF | WHILE [c] | ENDW                                       (HNC)
  void parse_macro(Block& block) {
    Control c;
    c.block = static_cast<std::uint32_t>(p_.blocks.size());  // the block is pushed after parsing
    c.offset = c.keyword = pos_;
    c.macro = true;
    c.first_arg = static_cast<std::uint32_t>(p_.control_args.size());
    const std::string kw = peek_letters();
    pos_ += static_cast<std::uint32_t>(kw.size());
    auto condition = [&] {
      skip_space();
      if (pos_ >= end_ || src_[pos_] != '[') throw LineError{pos_, fmt::format("{} needs its condition in [ ]", kw)};
      p_.control_args.push_back(parse_primary(0));
      c.arg_count = 1;
      skip_space();
      return peek_letters();
    };
    if (kw == "GOTO") {
      c.kind = ControlKind::kGoto;
      c.label_expr = parse_sequence_number(kw);
    } else if (kw == "IF") {
      const std::string next = condition();
      pos_ += static_cast<std::uint32_t>(next.size());
      if (next == "GOTO") {
        c.kind = ControlKind::kIfGoto;
        c.label_expr = parse_sequence_number(next);
      } else if (next == "THEN") {
        c.kind = ControlKind::kIfThen;
        skip_space();
        if (pos_ >= end_ || src_[pos_] != '#') {
          throw LineError{pos_, "IF [..] THEN takes one assignment (#i = ..); NC words go in a GOTO branch"};
        }
        parse_assignment();
      } else if (next.empty()) {
        c.kind = ControlKind::kIf;  // HNC: a block up to ELSE / ENDIF
      } else {
        throw LineError{pos_ - static_cast<std::uint32_t>(next.size()),
                        fmt::format("IF [..] is followed by GOTO n, THEN #i = .., or nothing (an IF .. ENDIF "
                                    "block), not '{}'",
                                    next)};
      }
    } else if (kw == "WHILE") {
      const std::string next = condition();
      if (next == "DO") {
        pos_ += 2;
        c.kind = ControlKind::kWhileDo;
        c.loop = parse_loop_id(next);
      } else if (next.empty()) {
        c.kind = ControlKind::kWhile;  // HNC: a loop up to ENDW
      } else {
        throw LineError{pos_, fmt::format("WHILE [..] is followed by DO m or nothing (a WHILE .. ENDW loop), "
                                          "not '{}'",
                                          next)};
      }
    } else if (kw == "DO" || kw == "END") {
      c.kind = kw == "DO" ? ControlKind::kDoLoop : ControlKind::kEndLoop;
      c.loop = parse_loop_id(kw);
    } else {
      c.kind = kw == "ELSE" ? ControlKind::kElse : kw == "ENDIF" ? ControlKind::kEndIf : ControlKind::kEndWhile;
    }
    comments_to_end(block, [&](const std::string& byte) {
      return fmt::format("unexpected {} after the {} statement; a macro statement has a block of its own", byte, kw);
    });
    block.flags |= kControl;
    p_.controls.push_back(c);
    track_nesting(c);
    macro_seen_ = true;
  }

  // GOTO's sequence number: a number, #n or [expr].
  std::uint32_t parse_sequence_number(const std::string& kw) {
    skip_space();
    const std::uint32_t at = pos_;
    if (pos_ < end_ && (is_digit(src_[pos_]) || src_[pos_] == '.')) return add_number(at, parse_plain_number());
    if (pos_ < end_ && (src_[pos_] == '#' || src_[pos_] == '[')) return parse_primary(0);
    throw LineError{at, fmt::format("{} needs a sequence number (GOTO 10, GOTO #1, GOTO [#1 + 10])", kw)};
  }

  // DO m / END m: m is 1, 2 or 3.
  std::uint8_t parse_loop_id(const std::string& kw) {
    skip_space();
    const std::uint32_t at = pos_;
    if (pos_ >= end_ || !is_digit(src_[pos_])) {
      throw LineError{at, fmt::format("{} needs its identification number (1 to {})", kw, kMacroLoopIds)};
    }
    const double m = parse_plain_number();
    if (m != std::floor(m) || m < 1 || m > kMacroLoopIds) {
      throw LineError{at, fmt::format("{} {}: the identification number is 1 to {}", kw, m, kMacroLoopIds)};
    }
    return static_cast<std::uint8_t>(m);
  }

  static bool is_function(const std::string& name) {
    return std::any_of(kFunctions.begin(), kFunctions.end(), [&](const NamedFunction& f) { return f.name == name; });
  }

  std::string peek_letters() const {
    std::string kw;
    for (std::uint32_t q = pos_; q < end_ && is_alpha(src_[q]); ++q) kw += upper(src_[q]);
    return kw;
  }

  // value := number | '[' expr ']' | '#' parameter | FUNC '[' expr ']' | sign value
  void parse_value(Word& w) {
    skip_space();
    const std::uint32_t at = pos_;
    bool negative = false;
    bool signed_value = false;
    if (pos_ < end_ && (src_[pos_] == '-' || src_[pos_] == '+')) {
      negative = src_[pos_] == '-';
      signed_value = true;
      ++pos_;
      skip_space();
    }
    if (pos_ < end_ && (is_digit(src_[pos_]) || src_[pos_] == '.')) {
      const double v = parse_plain_number();
      w.value = negative ? -v : v;
      if (last_point_) w.flags |= Word::kDecimalPoint;
      return;
    }
    if (pos_ >= end_ ||
        !(src_[pos_] == '[' || src_[pos_] == '#' || (is_alpha(src_[pos_]) && is_function(peek_letters())))) {
      throw LineError{signed_value ? at : w.offset, fmt::format("word {} has no value", w.letter)};
    }
    std::uint32_t node = parse_primary(0);
    if (negative) node = add_node(ExprOp::kNegate, at, node);
    w.set_expr(node);
  }

  double parse_plain_number() {
    // Fast path: digits and at most one point with no space inside, parsed in place.
    std::uint32_t q = pos_;
    bool digits = false;
    last_point_ = false;
    while (q < end_ && is_digit(src_[q])) ++q, digits = true;
    if (q < end_ && src_[q] == '.') {
      last_point_ = true;
      ++q;
      while (q < end_ && is_digit(src_[q])) ++q, digits = true;
    }
    const bool simple = digits && (q >= end_ || !(is_space(src_[q]) || src_[q] == '.'));
    if (simple && q - pos_ < 64) {
      double value = 0;
      const auto r = std::from_chars(src_.data() + pos_, src_.data() + q, value);
      if (r.ec != std::errc()) throw LineError{pos_, "number out of range"};
      pos_ = q;
      return value;
    }
    return parse_spaced_number();
  }

  double parse_spaced_number() {
    // Digits and at most one point; spaces inside a number are allowed, as on the controller.
    const std::uint32_t at = pos_;
    std::array<char, 64> buf{};
    std::size_t n = 0;
    bool digits = false;
    bool point = false;
    std::uint32_t q = pos_;
    std::uint32_t last = pos_;
    while (q < end_) {
      const char c = src_[q];
      if (is_digit(c)) {
        digits = true;
      } else if (c == '.') {
        if (point) throw LineError{q, "number has a second decimal point"};
        point = last_point_ = true;
      } else if (is_space(c)) {
        ++q;
        continue;
      } else {
        break;
      }
      if (n + 1 >= buf.size()) throw LineError{at, "number longer than 63 digits"};
      buf[n++] = c;
      last = ++q;
    }
    if (!digits) throw LineError{at, "number expected"};
    pos_ = last;
    double value = 0;
    const auto r = std::from_chars(buf.data(), buf.data() + n, value);
    if (r.ec != std::errc()) throw LineError{at, "number out of range"};
    return value;
  }

  void parse_assignment() {
    const std::uint32_t at = pos_;
    const std::uint32_t target = parse_parameter(0);
    skip_space();
    if (pos_ >= end_ || src_[pos_] != '=') {
      throw LineError{at, "parameter reference outside a word; expected '#n = value'"};
    }
    ++pos_;
    const std::uint32_t value = parse_binary(0, 0);
    Word w;
    w.letter = '#';
    w.offset = at;
    w.set_expr(static_cast<std::uint32_t>(p_.assignments.size()));
    const std::uint32_t length = pos_ - at;
    if (length > std::numeric_limits<std::uint16_t>::max()) {
      throw LineError{at, fmt::format("assignment of {} bytes; at most 65535", length)};
    }
    w.length = static_cast<std::uint16_t>(length);
    p_.assignments.push_back({target, value});
    p_.words.push_back(w);
  }

  // '#' already at pos_.
  std::uint32_t parse_parameter(int depth) {
    const std::uint32_t at = pos_;
    ++pos_;
    skip_space();
    if (pos_ >= end_) throw LineError{at, "'#' without a parameter number"};
    const char c = src_[pos_];
    if (c == '<') {
      const std::string name = read_name(at, "named parameter");
      std::uint32_t index = 0;
      while (index < p_.names.size() && p_.names[index] != name) ++index;
      if (index == p_.names.size()) p_.names.push_back(name);
      const std::uint32_t node = add_node(ExprOp::kNamed, at);
      p_.exprs[node].name = index;
      return node;
    }
    std::uint32_t number;
    if (is_digit(c) || c == '.') {
      number = add_number(at, parse_plain_number());
    } else if (c == '[' || c == '#' || (is_alpha(c) && is_function(peek_letters()))) {
      number = parse_primary(depth + 1);  // #[expr], ##n, #ATAN[..]/[..]
    } else {
      throw LineError{at, fmt::format("'#' followed by {}, not a parameter number", describe_byte(c))};
    }
    return add_node(ExprOp::kParameter, at, number);
  }

  std::uint32_t parse_primary(int depth) {
    if (depth > kMaxExpressionDepth) {
      throw LineError{pos_, fmt::format("expression nested deeper than {}", kMaxExpressionDepth)};
    }
    skip_space();
    if (pos_ >= end_) throw LineError{end_, "expression ends too early"};
    const std::uint32_t at = pos_;
    const char c = src_[pos_];
    if (c == '[') {
      ++pos_;
      const std::uint32_t node = parse_binary(0, depth + 1);
      expect_close(at);
      return node;
    }
    if (c == '#') return parse_parameter(depth + 1);
    if (is_digit(c) || c == '.') return add_number(at, parse_plain_number());
    if (c == '-' || c == '+') {
      ++pos_;
      const std::uint32_t operand = parse_primary(depth + 1);
      return c == '-' ? add_node(ExprOp::kNegate, at, operand) : operand;
    }
    if (is_alpha(c)) return parse_function(depth);
    throw LineError{at, fmt::format("unexpected {} in expression", describe_byte(c))};
  }

  std::uint32_t parse_function(int depth) {
    const std::uint32_t at = pos_;
    const std::string name = peek_letters();
    pos_ += static_cast<std::uint32_t>(name.size());
    const NamedFunction* f = nullptr;
    for (const auto& candidate : kFunctions) {
      if (candidate.name == name) f = &candidate;
    }
    if (!f) throw LineError{at, fmt::format("unknown function '{}'", name)};
    skip_space();
    if (pos_ >= end_ || src_[pos_] != '[') {
      throw LineError{pos_, fmt::format("function {} needs its argument in [ ]", name)};
    }
    const std::uint32_t open = pos_++;
    const std::uint32_t arg = parse_binary(0, depth + 1);
    expect_close(open);
    if (f->function == Function::kExists && p_.exprs[arg].op != ExprOp::kNamed &&
        p_.exprs[arg].op != ExprOp::kParameter) {
      throw LineError{open, "EXISTS takes a parameter: EXISTS[#<name>] or EXISTS[#n]"};
    }
    if (f->function == Function::kAtan) {
      // ATAN[y]/[x] is the two-argument arctangent.
      std::uint32_t q = pos_;
      while (q < end_ && is_space(src_[q])) ++q;
      if (q + 1 < end_ && src_[q] == '/') {
        std::uint32_t r = q + 1;
        while (r < end_ && is_space(src_[r])) ++r;
        if (r < end_ && src_[r] == '[') {
          pos_ = r + 1;
          const std::uint32_t x = parse_binary(0, depth + 1);
          expect_close(r);
          return add_node(ExprOp::kAtan2, at, arg, x);
        }
      }
    }
    const std::uint32_t node = add_node(ExprOp::kFunction, at, arg);
    p_.exprs[node].function = f->function;
    return node;
  }

  void expect_close(std::uint32_t open) {
    skip_space();
    if (pos_ < end_ && (src_[pos_] == 'e' || src_[pos_] == 'E') && pos_ > 0 && is_digit(src_[pos_ - 1])) {
      // Not a word inside brackets: a number written as in C ("1e3").
      throw LineError{pos_, "exponent notation ('1e3') is not NC syntax; write the number out (1000)"};
    }
    if (pos_ >= end_ || src_[pos_] != ']') throw LineError{open, "'[' without matching ']'"};
    ++pos_;
  }

  // Precedence climbing over binary operators with precedence >= min_precedence.
  std::uint32_t parse_binary(int min_precedence, int depth) {
    std::uint32_t lhs = parse_primary(depth + 1);
    while (true) {
      const std::uint32_t save = pos_;
      ExprOp op;
      int precedence;
      std::uint32_t width;
      if (!peek_operator(op, precedence, width) || precedence < min_precedence) {
        pos_ = save;
        return lhs;
      }
      const std::uint32_t at = pos_;
      pos_ += width;
      // ** is right associative, the rest left associative.
      const int next = op == ExprOp::kPower ? precedence : precedence + 1;
      const std::uint32_t rhs = parse_binary(next, depth + 1);
      lhs = add_node(op, at, lhs, rhs);
    }
  }

  bool peek_operator(ExprOp& op, int& precedence, std::uint32_t& width) {
    skip_space();
    if (pos_ >= end_) return false;
    const char c = src_[pos_];
    width = 1;
    switch (c) {
      case '+':
        op = ExprOp::kAdd;
        precedence = 3;
        return true;
      case '-':
        op = ExprOp::kSubtract;
        precedence = 3;
        return true;
      case '/':
        op = ExprOp::kDivide;
        precedence = 4;
        return true;
      case '*':
        if (pos_ + 1 < end_ && src_[pos_ + 1] == '*') {
          op = ExprOp::kPower;
          precedence = 5;
          width = 2;
        } else {
          op = ExprOp::kMultiply;
          precedence = 4;
        }
        return true;
      default:
        break;
    }
    if (!is_alpha(c)) return false;
    const std::string word = peek_letters();
    for (const auto& candidate : kWordOps) {
      if (candidate.name == word) {
        op = candidate.op;
        precedence = candidate.precedence;
        width = static_cast<std::uint32_t>(word.size());
        return true;
      }
    }
    return false;
  }

  std::uint32_t add_number(std::uint32_t at, double v) {
    const std::uint32_t node = add_node(ExprOp::kNumber, at);
    p_.exprs[node].number = v;
    return node;
  }

  std::uint32_t add_node(ExprOp op, std::uint32_t at, std::uint32_t lhs = kNone, std::uint32_t rhs = kNone) {
    ExprNode n;
    n.op = op;
    n.offset = at;
    n.lhs = lhs;
    n.rhs = rhs;
    p_.exprs.push_back(n);
    return static_cast<std::uint32_t>(p_.exprs.size() - 1);
  }

  void skip_paren_comment() {
    const std::uint32_t at = pos_;
    const auto close = src_.find(')', pos_);
    if (close == std::string_view::npos || close >= end_) {
      throw LineError{at, "comment '(' not closed on its line"};
    }
    check_comment_bytes(pos_, static_cast<std::uint32_t>(close));
    pos_ = static_cast<std::uint32_t>(close + 1);
  }

  void check_comment_bytes(std::uint32_t from, std::uint32_t to) const {
    const void* nul = std::memchr(src_.data() + from, '\0', to - from);
    if (nul) {
      throw LineError{static_cast<std::uint32_t>(static_cast<const char*>(nul) - src_.data()), "NUL byte in NC text"};
    }
  }

  void skip_space() {
    while (pos_ < end_ && is_space(src_[pos_])) ++pos_;
  }

  Program& p_;
  Diagnostics& d_;
  std::string_view src_;
  const std::function<void(std::size_t, std::size_t)>& progress_;
  std::uint32_t pos_ = 0;
  std::uint32_t end_ = 0;
  bool last_point_ = false;  // the last number parsed had a decimal point
  bool macro_seen_ = false;  // a macro B statement or HNC block form has been read
  std::vector<Control> open_controls_;
};

}  // namespace

bool ParseResult::ok() const {
  for (const auto& d : diagnostics) {
    if (d.severity == Severity::kError) return false;
  }
  return true;
}

ParseResult parse(std::string file, std::string source, const ParseOptions& options) {
  require_valid(options, "ParseOptions");
  ParseResult result;
  result.program.file = std::move(file);
  result.program.source = std::move(source);
  Diagnostics diagnostics(result.program.file, options.max_errors);
  Parser(result.program, diagnostics, options).run();
  result.diagnostics = diagnostics.items();
  return result;
}

std::optional<std::string> ParseOptions::invalid() const {
  if (max_errors < 1) return out_of_range("max_errors", static_cast<double>(max_errors), ">= 1");
  return std::nullopt;
}

}  // namespace ndcomp::nc
