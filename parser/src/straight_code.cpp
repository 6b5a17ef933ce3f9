// The program as it ran, written out as straight code (ResolveOptions::straight_code).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <utility>

#include "resolver.hpp"

namespace ndcomp::nc::detail {

void Resolver::record_straight(const Word& w, double v) {
  if (w.is_literal()) {
    straight_words_.push_back({w.letter, v, std::string(p_->text(w))});
    return;
  }
  straight_literal_ = false;
  // The shortest decimals that read back as the same double: the prediction is then the
  // program's to the last bit (ten decimals moved a plan of the predictor by 0.4 s). A point
  // on all but codes and counts keeps the value off `--integer-units`' least increments.
  std::array<char, 400> buf;
  const double value = std::fabs(v) < kStraightZero ? 0.0 : v;
  std::string text(buf.data(), std::to_chars(buf.data(), buf.data() + buf.size(), value, std::chars_format::fixed).ptr);
  const bool code = std::string_view("GMNTHDLPO").find(w.letter) != std::string_view::npos;
  if (!code && text.find('.') == std::string::npos) text += '.';
  straight_words_.push_back({w.letter, v, w.letter + text});
}

void Resolver::write_straight(const Block& b, Flow flow) {
  // An M99 of the main program stays: it ends (or restarts) the program, it returns nowhere.
  const bool call = flow == Flow::kCall || (flow == Flow::kReturn && !stack_.empty());
  if (call) ++straight_.control_runs;
  if (src_ == 0) ++runs_[pc_];
  std::string line;
  if (straight_literal_ && !call && !(b.flags & kBlockDelete)) {
    line = p_->text(b);
  } else {
    for (const StraightWord& w : straight_words_) {
      const bool call_word =
          (w.letter == 'M' && (w.value == 98 || w.value == 99)) || w.letter == 'P' || w.letter == 'L';
      if (call && call_word) continue;
      if (!line.empty()) line += ' ';
      line += w.text;
    }
    if (line.empty()) return;  // assignments alone, or a call
  }
  (straight_.text += line) += '\n';
  ++straight_.blocks;
  if (src_ != 0) ++straight_.from_other_files;
}

StraightCode Resolver::finish_straight_code() {
  // A tape's closing '%', which the run does not reach after its M30.
  const Program& p = main();
  if (!p.blocks.empty() && (p.blocks.front().flags & kPercentLine) && !(p.blocks.front().flags & kProgramLabel) &&
      !straight_.text.ends_with("%\n")) {
    straight_.text += "%\n";
  }
  std::vector<std::string> ranges;
  for (std::uint32_t i = 0; i < runs_.size(); ++i) {
    if (runs_[i] < 2) continue;
    std::uint32_t j = i;
    while (j + 1 < runs_.size() && runs_[j + 1] >= 2) ++j;
    ranges.push_back(j == i ? fmt::format("{}", p.blocks[i].line)
                            : fmt::format("{}-{}", p.blocks[i].line, p.blocks[j].line));
    for (std::uint32_t k = i; k <= j; ++k) straight_.most_runs = std::max<std::size_t>(straight_.most_runs, runs_[k]);
    i = j;
  }
  constexpr std::size_t kRangesShown = 8;
  for (std::size_t k = 0; k < std::min(ranges.size(), kRangesShown); ++k) {
    straight_.repeated_lines += (k ? ", " : "") + ranges[k];
  }
  if (ranges.size() > kRangesShown) straight_.repeated_lines += ", ...";
  return std::move(straight_);
}

}  // namespace ndcomp::nc::detail
