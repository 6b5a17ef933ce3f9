#include "ndcomp/emitter/emitter.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <iterator>
#include <optional>
#include <string_view>

#include "ndcomp/core/axes.hpp"
#include "ndcomp/core/memory.hpp"
#include "ndcomp/core/options.hpp"
#include "ndcomp/core/units.hpp"

namespace ndcomp::emit {
namespace {

using nc::Block;
using nc::Program;
using nc::Word;

// Canonical order in which missing words are added.
constexpr std::string_view kWordOrder = "GXYZABCIJKRF";

int order_of(char letter) {
  const auto p = kWordOrder.find(letter);
  return p == std::string_view::npos ? static_cast<int>(kWordOrder.size()) : static_cast<int>(p);
}

bool is_space(char c) { return c == ' ' || c == '\t'; }

/// Offset where the value of word w starts (after its letter and any spaces).
std::uint32_t value_offset(const Program& p, const Word& w) {
  std::uint32_t q = w.offset + 1;
  while (q < w.offset + w.length && is_space(p.source[q])) ++q;
  return q;
}

/// Terminator of the line of block b ("\r\n", "\n" or none at the end of the file).
std::string_view terminator(const Program& p, const Block& b) {
  const std::size_t end = b.offset + b.length;
  if (end < p.source.size() && p.source[end] == '\r') {
    return end + 1 < p.source.size() && p.source[end + 1] == '\n' ? "\r\n" : "\r";  // CR only: classic Mac OS
  }
  if (end < p.source.size()) return "\n";
  return "";
}

struct Formatter {
  const Program& p;
  const EmitOptions& o;
  StyleBook& styles;

  std::string value_text(const Word* source_word, char letter, double value) const {
    return format_number(value, styles.of(source_word, letter));
  }

  /// Separator used between words of block b: a space when its first two words have one.
  std::string_view separator(const Block& b) const {
    if (b.word_count >= 2) {
      const Word* w = p.begin_words(b);
      const std::uint32_t gap = w[1].offset;
      if (gap > 0 && !is_space(p.source[gap - 1])) return "";
    }
    return " ";
  }

  /// Appends block b with word values replaced or added; `values` has one entry per letter.
  void edited_block(std::string& out, const Block& b, const std::vector<WordValue>& values) const {
    Done done;
    std::size_t cursor = b.offset;
    const Word* last_word = nullptr;
    for (const Word* w = p.begin_words(b); w != p.end_words(b); ++w) {
      // Add missing words that come before w in canonical order, right before it.
      if (w->letter != 'N' && w->letter != 'O' && w->letter != '#') {
        for (std::size_t i = 0; i < values.size(); ++i) {
          if (done[i] || has_letter(b, values[i].letter)) continue;
          if (order_of(values[i].letter) < order_of(w->letter) &&
              (!last_word || order_of(values[i].letter) > order_of(last_word->letter))) {
            out.append(p.source, cursor, w->offset - cursor);
            cursor = w->offset;
            out += values[i].letter;
            out += value_text(nullptr, values[i].letter, values[i].value);
            out += separator(b);
            done[i] = true;
          }
        }
        last_word = w;
      }
      for (std::size_t i = 0; i < values.size(); ++i) {
        if (done[i] || values[i].letter != w->letter) continue;
        const std::uint32_t v = value_offset(p, *w);
        const std::string replacement = value_text(w, w->letter, values[i].value);
        out.append(p.source, cursor, v - cursor);
        const std::string_view old(p.source.data() + v, w->offset + w->length - v);
        out += (w->is_literal() && same_number(old, replacement)) ? std::string(old) : replacement;
        cursor = w->offset + w->length;
        done[i] = true;
      }
    }
    // Words still missing go after the last word.
    const std::size_t tail = last_word ? last_word->offset + last_word->length : b.offset;
    if (cursor < tail) {
      out.append(p.source, cursor, tail - cursor);
      cursor = tail;
    }
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (done[i]) continue;
      if (last_word || b.word_count > 0) out += separator(b);
      out += values[i].letter;
      out += value_text(nullptr, values[i].letter, values[i].value);
    }
    out.append(p.source, cursor, b.offset + b.length - cursor);
  }

  /// Which of a block's values are written: at most one value per letter, so 64 bits suffice.
  struct Done {
    std::uint64_t bits = 0;
    struct Ref {
      std::uint64_t& bits;
      std::size_t i;
      operator bool() const { return bits & (std::uint64_t{1} << i); }  // NOLINT
      Ref& operator=(bool v) {
        if (v) bits |= std::uint64_t{1} << i;
        return *this;
      }
    };
    Ref operator[](std::size_t i) { return {bits, i}; }
  };

  bool has_letter(const Block& b, char letter) const { return p.find_word(b, letter) != nullptr; }

  /// The original text when it reads the same number as the replacement (keeps "X 1 0").
  static bool same_number(std::string_view old, const std::string& replacement) {
    std::string compact;
    for (char c : old) {
      if (!is_space(c)) compact += c;
    }
    return compact == replacement;
  }

  /// An inserted block, written like block `like`: its words without N, in its order, with
  /// `values` applied; then the marker comment.
  std::string inserted_block(const Block& like, const std::vector<WordValue>& values) const {
    std::string out;
    const std::string_view sep = separator(like);
    Done done;
    auto append_word = [&](char letter, const std::string& value) {
      if (!out.empty()) out += sep;
      out += letter;
      out += value;
    };
    for (const Word* w = p.begin_words(like); w != p.end_words(like); ++w) {
      if (w->letter == 'N' || w->letter == 'O' || w->letter == '#') continue;
      bool replaced = false;
      for (std::size_t i = 0; i < values.size(); ++i) {
        if (!done[i] && values[i].letter == w->letter) {
          append_word(w->letter, value_text(w, w->letter, values[i].value));
          done[i] = true;
          replaced = true;
          break;
        }
      }
      if (!replaced) {
        out += out.empty() ? "" : sep;
        out += p.text(*w);
      }
    }
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (!done[i]) append_word(values[i].letter, value_text(nullptr, values[i].letter, values[i].value));
    }
    if (!out.empty()) out += ' ';
    out += o.insert_marker;
    return out;
  }
};

}  // namespace

void ProgramEdit::set(std::uint32_t block, char letter, double value) {
  changes_.push_back({block, letter, value, static_cast<std::uint32_t>(changes_.size())});
}

void ProgramEdit::insert_after(std::uint32_t after_block, std::uint32_t like_block, std::vector<WordValue> values) {
  inserts_.push_back({after_block, like_block, std::move(values), static_cast<std::uint32_t>(inserts_.size())});
}

NumberStyle number_style(std::string_view text) {
  NumberStyle s;
  std::size_t q = 1;  // after the letter
  while (q < text.size() && is_space(text[q])) ++q;
  if (q < text.size() && (text[q] == '+' || text[q] == '-')) {
    s.plus = text[q] == '+';
    ++q;
  }
  int int_digits = 0;
  int decimals = 0;
  bool point = false;
  for (; q < text.size(); ++q) {
    const char c = text[q];
    if (c == '.') {
      point = true;
    } else if (c >= '0' && c <= '9') {
      (point ? decimals : int_digits)++;
    } else if (!is_space(c)) {
      break;
    }
  }
  s.point = point;
  s.decimals = decimals;
  s.leading_zero = !point || int_digits > 0;
  return s;
}

NumberStyle StyleBook::of(const Word* source_word, char letter) {
  NumberStyle s;
  if (source_word && source_word->is_literal()) {
    s = number_style(p_.text(*source_word));
  } else if (const int i = letter - 'A'; i >= 0 && i < 26) {
    if (!done_[i]) {
      done_[i] = true;
      for (const Word& w : p_.words) {
        if (w.letter != letter || !w.is_literal()) continue;
        const NumberStyle first = number_style(p_.text(w));
        if (first.point) {
          style_[i] = first;
          break;
        }
      }
    }
    s = style_[i];
  }
  if (s.decimals < min_decimals_) {
    s.decimals = min_decimals_;
    s.point = true;
  }
  return s;
}

NumberStyle StyleBook::in_block(std::uint32_t block, char letter) {
  return of(p_.find_word(p_.blocks[block], letter), letter);
}

double written_value(double value, const NumberStyle& style) {
  static constexpr std::array<double, 10> kPow10{1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
  const int decimals = std::clamp(style.decimals, 0, 9);
  const double rounded = std::round(value * kPow10[decimals]) / kPow10[decimals];
  return rounded == 0 ? 0 : rounded;  // -0.0 == 0 too: this makes it +0, so no "-0.000"
}

namespace {
/// Internal units per file unit of an axis word, as the parser scales it: mm per inch (G20),
/// rad per deg.
double internal_per_file_unit(int axis, bool inch) {
  if (axis >= 3) return units::kRadPerDeg;
  return inch ? units::kMmPerInch : 1.0;
}
/// File units per internal unit: 1/25.4 in per mm (G20), deg per rad.
double file_units_per_internal(int axis, bool inch) { return 1 / internal_per_file_unit(axis, inch); }
}  // namespace

WordValue axis_word(const nc::Move& move, int axis, double target, double start) {
  const bool incremental = (move.flags & nc::kIncremental) != 0;
  return {axes::kAxisLetters[static_cast<std::size_t>(axis)],
          (incremental ? target - start : target) * file_units_per_internal(axis, (move.flags & nc::kInch) != 0)};
}

double written_target(const nc::Move& move, int axis, double target, double start, const NumberStyle& style) {
  // Scaled as the parser scales the word it reads, so that the value is the one read back to
  // the last bit (a division by the inverse differs in the last bit of some values).
  const double written = written_value(axis_word(move, axis, target, start).value, style) *
                         internal_per_file_unit(axis, (move.flags & nc::kInch) != 0);
  return (move.flags & nc::kIncremental) != 0 ? start + written : written;
}

WordValue inverse_time_word(double per_second) { return {'F', per_second * units::kSecondsPerMinute}; }

double written_inverse_time(double per_second, const NumberStyle& style) {
  return written_value(inverse_time_word(per_second).value, style) / units::kSecondsPerMinute;
}

std::vector<std::uint8_t> editable_moves(const nc::Program& program, const nc::Toolpath& toolpath) {
  std::vector<std::uint32_t> moves_of_block(program.blocks.size(), 0);
  for (const nc::Move& mv : toolpath.moves) ++moves_of_block[mv.block];
  std::vector<std::uint8_t> out(toolpath.moves.size(), 0);
  for (std::size_t j = 0; j < toolpath.moves.size(); ++j) {
    const nc::Move& mv = toolpath.moves[j];
    const Block& b = program.blocks[mv.block];
    const bool polar = program.find_word(b, '@') || program.find_word(b, '^');
    const std::uint16_t frame_before = j > 0 ? toolpath.moves[j - 1].frame : 0;
    out[j] = moves_of_block[mv.block] == 1 && (mv.kind == nc::MoveKind::kLinear || mv.kind == nc::MoveKind::kRapid) &&
             !polar && (!(mv.flags & nc::kIncremental) || mv.frame == frame_before);
  }
  return out;
}

bool copy_only_moves(const nc::Program& program, const nc::Block& block) {
  static constexpr double kModalCodes[] = {0, 1, 17, 18, 19, 21, 40, 49, 54, 55, 56, 57, 58, 59, 61, 64, 90, 93, 94};
  for (const Word* w = program.begin_words(block); w != program.end_words(block); ++w) {
    if (std::string_view("NXYZABCF").find(w->letter) != std::string_view::npos) continue;
    if (w->letter != 'G' || !w->is_literal() ||
        std::find(std::begin(kModalCodes), std::end(kModalCodes), w->value) == std::end(kModalCodes)) {
      return false;
    }
  }
  return true;
}

std::string format_number(double value, const NumberStyle& style) {
  const int decimals = std::clamp(style.decimals, 0, 9);
  const double rounded = written_value(value, style);
  std::array<char, 64> buf;
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), rounded, std::chars_format::fixed, decimals);
  std::string s(buf.data(), r.ptr);
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  if (style.point && decimals == 0) s += '.';
  if (!style.leading_zero) {
    const std::size_t digit = s[0] == '-' ? 1 : 0;
    if (s.size() > digit + 1 && s[digit] == '0' && s[digit + 1] == '.') s.erase(digit, 1);
  }
  if (style.plus && s[0] != '-') s.insert(s.begin(), '+');
  return s;
}

std::string emit(const Program& p, const ProgramEdit& edit, const EmitOptions& options) {
  require_valid(options, "EmitOptions");
  // Edits made in program order (the usual case) are used as they are; others are sorted.
  auto in_order = [](const auto& items, auto key) {
    auto sorted = items;
    std::stable_sort(sorted.begin(), sorted.end(), [&](const auto& a, const auto& b) { return key(a) < key(b); });
    return sorted;
  };
  auto by_block = [](const ProgramEdit::Change& c) { return c.block; };
  auto by_after = [](const ProgramEdit::Insert& i) { return i.after_block; };
  std::vector<ProgramEdit::Change> sorted_changes;
  std::vector<ProgramEdit::Insert> sorted_inserts;
  const bool changes_sorted = std::is_sorted(edit.changes_.begin(), edit.changes_.end(),
                                             [&](const auto& a, const auto& b) { return by_block(a) < by_block(b); });
  const bool inserts_sorted = std::is_sorted(edit.inserts_.begin(), edit.inserts_.end(),
                                             [&](const auto& a, const auto& b) { return by_after(a) < by_after(b); });
  if (!changes_sorted) sorted_changes = in_order(edit.changes_, by_block);
  if (!inserts_sorted) sorted_inserts = in_order(edit.inserts_, by_after);
  const auto& changes = changes_sorted ? edit.changes_ : sorted_changes;
  const auto& inserts = inserts_sorted ? edit.inserts_ : sorted_inserts;
  StyleBook styles(p, options.min_decimals);
  const Formatter f{p, options, styles};

  std::string out;
  reserve_huge(out, p.source.size() + p.source.size() / 8 + 256);
  std::size_t cursor = 0;
  // Header comment: after the opening '%' and program-number lines.
  if (!options.header.empty()) {
    std::size_t after = 0;
    for (const Block& b : p.blocks) {
      if (!(b.flags & (nc::kPercentLine | nc::kProgramLabel))) break;
      after = b.offset + b.length + terminator(p, b).size();
    }
    const std::string_view eol = p.blocks.empty() ? std::string_view("\n") : terminator(p, p.blocks.front());
    out.append(p.source, 0, after);
    if (after > 0 && (p.source[after - 1] != '\n')) out += eol.empty() ? "\n" : eol;
    for (const auto& line : options.header) {
      out += '(';
      for (const char c : line) out += c == '(' ? '[' : c == ')' ? ']' : c;  // a comment cannot nest
      out += ')';
      out += eol.empty() ? "\n" : eol;
    }
    cursor = after;
  }
  std::size_t ci = 0;
  std::size_t ii = 0;
  std::vector<WordValue> values;
  while (ci < changes.size() || ii < inserts.size()) {
    const std::uint32_t next_change = ci < changes.size() ? changes[ci].block : nc::kNone;
    const std::uint32_t next_insert = ii < inserts.size() ? inserts[ii].after_block : nc::kNone;
    const std::uint32_t bi = std::min(next_change, next_insert);
    if (bi >= p.blocks.size()) break;
    const Block& b = p.blocks[bi];
    out.append(p.source, cursor, b.offset - cursor);
    values.clear();
    // Later set() calls for the same word win.
    for (; ci < changes.size() && changes[ci].block == bi; ++ci) {
      auto same = std::find_if(values.begin(), values.end(),
                               [&](const WordValue& v) { return v.letter == changes[ci].letter; });
      if (same != values.end())
        same->value = changes[ci].value;
      else
        values.push_back({changes[ci].letter, changes[ci].value});
    }
    if (values.empty()) {
      out += p.text(b);
    } else {
      f.edited_block(out, b, values);
    }
    cursor = b.offset + b.length;
    const std::string_view eol = terminator(p, b);
    for (; ii < inserts.size() && inserts[ii].after_block == bi; ++ii) {
      out += eol.empty() ? std::string_view("\n") : eol;
      out += f.inserted_block(p.blocks[inserts[ii].like_block], inserts[ii].values);
    }
  }
  out.append(p.source, cursor, std::string::npos);
  return out;
}

std::optional<std::string> EmitOptions::invalid() const {
  if (min_decimals < 0 || min_decimals > 9) return out_of_range("min_decimals", min_decimals, "in [0, 9]");
  return std::nullopt;
}

}  // namespace ndcomp::emit
