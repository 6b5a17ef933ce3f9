// The resolver's call stack at run time: o-word control flow (LinuxCNC), M98 and G65 calls,
// GOTO and sequence numbers (Fanuc macro B).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "ndcomp/core/files.hpp"
#include "resolver.hpp"

namespace ndcomp::nc::detail {

void Resolver::run_control(const Control& c) {
  const std::uint32_t i = index_of(c);
  const auto& partner = links().partner;
  auto condition = [&](const Control& k) { return eval(p_->control_args[k.first_arg]) != 0; };
  switch (c.kind) {
    case ControlKind::kGoto:
      pc_ = goto_target(c);
      return;
    case ControlKind::kIfGoto:
      pc_ = condition(c) ? goto_target(c) : pc_ + 1;
      return;
    case ControlKind::kIfThen:
      if (condition(c)) {
        gather(p_->blocks[pc_]);
        apply_assignments(p_->blocks[pc_]);
      }
      ++pc_;
      return;
    case ControlKind::kWhileDo:
      pc_ = condition(c) ? pc_ + 1 : block_of(partner[i]) + 1;
      return;
    case ControlKind::kDoLoop:
      ++pc_;
      return;
    case ControlKind::kEndLoop:
      pc_ = block_of(partner[i]);  // the WHILE's test, or the DO
      return;
    case ControlKind::kSub:  // a definition: its body runs when called
      pc_ = block_of(partner[i]) + 1;
      return;
    case ControlKind::kCall:
      call(c);
      return;
    case ControlKind::kEndSub:
    case ControlKind::kReturn:
      return_from(c);
      return;
    case ControlKind::kIf:
      for (std::uint32_t k = i;; k = partner[k]) {
        const Control& branch = p_->controls[k];
        if (branch.kind == ControlKind::kEndIf || branch.kind == ControlKind::kElse || condition(branch)) {
          pc_ = branch.block + 1;
          return;
        }
      }
    case ControlKind::kElseIf:
    case ControlKind::kElse:  // the branch before ran: the chain is done
      pc_ = block_of(links().endif[i]) + 1;
      return;
    case ControlKind::kEndIf:
    case ControlKind::kDo:
      ++pc_;
      return;
    case ControlKind::kWhile:
      if (links().closes_do[i]) {
        pc_ = condition(c) ? block_of(partner[i]) + 1 : pc_ + 1;
      } else {
        pc_ = condition(c) ? pc_ + 1 : block_of(partner[i]) + 1;
      }
      return;
    case ControlKind::kEndWhile:
      pc_ = block_of(partner[i]);
      return;
    case ControlKind::kRepeat: {
      const double v = eval(p_->control_args[c.first_arg]);
      const double count = std::round(v);
      if (!(count <= 1e15)) throw BlockError{c.keyword, fmt::format("repeat count {} is not a number of passes", v)};
      if (count < 1) {
        pc_ = block_of(partner[i]) + 1;
        return;
      }
      std::erase_if(repeats_, [&](const RepeatCount& r) { return r.control == i; });
      repeats_.push_back({i, static_cast<std::int64_t>(count)});
      ++pc_;
      return;
    }
    case ControlKind::kEndRepeat: {
      const std::uint32_t opener = partner[i];
      const auto it =
          std::find_if(repeats_.begin(), repeats_.end(), [&](const RepeatCount& r) { return r.control == opener; });
      if (it != repeats_.end() && --it->left > 0) {
        pc_ = block_of(opener) + 1;
        return;
      }
      if (it != repeats_.end()) repeats_.erase(it);
      ++pc_;
      return;
    }
    case ControlKind::kBreak: {
      pc_ = block_of(partner[partner[i]]) + 1;  // after the end of the while or do loop
      return;
    }
    case ControlKind::kContinue:   // of a while loop (the linker refuses one of a do loop)
      pc_ = block_of(partner[i]);  // the while's test
      return;
  }
}

void Resolver::call(const Control& c) {
  std::string label;
  if (c.label != kNone) {
    label = p_->labels[c.label];
  } else {
    const double v = eval(c.label_expr);
    if (v != std::floor(v) || !(v >= 0 && v <= 99999999)) {
      throw BlockError{c.offset, fmt::format("o[{}]: an o-word number is a whole number from 0 to 99999999", v)};
    }
    label = fmt::format("{}", static_cast<long long>(v));
  }
  const auto [source, sub] = find_sub(c, label);
  if (oword_depth() >= o_.max_oword_depth) {
    throw BlockError{c.offset, fmt::format("o-word calls nested deeper than {} (LinuxCNC's limit; recursion "
                                           "that does not end?)",
                                           o_.max_oword_depth)};
  }
  std::array<double, kLocalParameters> args{};
  for (std::uint32_t k = 0; k < c.arg_count; ++k) args[k] = eval(p_->control_args[c.first_arg + k]);
  CallFrame f;
  f.oword = true;
  f.source = src_;
  f.return_block = pc_ + 1;
  f.sub_source = source;
  f.sub_control = sub;
  // #1-#30 are the arguments (unset ones 0, as LinuxCNC 2.9 runs it), the caller's come back.
  for (int k = 0; k < kLocalParameters; ++k) {
    f.saved_locals[k] = read_parameter(k + 1);
    params_[k + 1] = args[k];
  }
  for (std::uint32_t id = 0; id < named_.size(); ++id) {
    if (named_set_[id] && !is_global(id)) {
      f.saved_named.emplace_back(id, named_[id]);
      named_set_[id] = false;
    }
  }
  f.saved_repeats = std::exchange(repeats_, {});
  set_named("_value", 0);
  set_named("_value_returned", 0);
  if (src_ == 0 && source != 0) attribution_block_ = pc_;
  stack_.push_back(std::move(f));
  switch_to(source);
  pc_ = block_of(sub) + 1;
}

void Resolver::return_from(const Control& c) {
  const std::uint32_t sub = links().partner[index_of(c)];
  if (stack_.empty() || !stack_.back().oword || stack_.back().sub_source != src_ || stack_.back().sub_control != sub) {
    throw BlockError{c.offset, fmt::format("{} reached without a call of it", control_name(src_, sub))};
  }
  if (c.arg_count > 0) {
    const double value = eval(p_->control_args[c.first_arg]);
    set_named("_value", value);
    set_named("_value_returned", 1);
  }
  CallFrame& f = stack_.back();
  for (int k = 0; k < kLocalParameters; ++k) params_[k + 1] = f.saved_locals[k];
  for (std::uint32_t id = 0; id < named_.size(); ++id) {
    if (!is_global(id)) named_set_[id] = false;
  }
  for (const auto& [id, value] : f.saved_named) named_[id] = value, named_set_[id] = true;
  repeats_ = std::move(f.saved_repeats);
  pc_ = f.return_block;
  switch_to(f.source);
  stack_.pop_back();
}

std::pair<std::uint32_t, std::uint32_t> Resolver::find_sub(const Control& c, const std::string& label) {
  auto defined_in = [&](std::uint32_t s) -> std::optional<std::uint32_t> {
    const Program& p = *sources_[s].program;
    const auto it = std::find(p.labels.begin(), p.labels.end(), label);
    if (it == p.labels.end()) return std::nullopt;
    const std::uint32_t sub = sources_[s].links.sub_of_label[static_cast<std::size_t>(it - p.labels.begin())];
    if (sub == kNone) return std::nullopt;
    return sub;
  };
  if (const auto sub = defined_in(src_)) return {src_, *sub};
  for (std::uint32_t s = 0; s < sources_.size(); ++s) {
    if (const auto sub = defined_in(s)) return {s, *sub};
  }
  const std::string name = detail::written_label(label);
  std::vector<std::filesystem::path> dirs(o_.subroutine_path.begin(), o_.subroutine_path.end());
  dirs.push_back(std::filesystem::path(main().file).parent_path());
  for (const auto& dir : dirs) {
    const std::filesystem::path file = (dir.empty() ? std::filesystem::path(".") : dir) / (label + ".ngc");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) continue;
    const std::uint32_t s = load(c, file.string());
    if (const auto sub = defined_in(s)) return {s, *sub};
    throw BlockError{c.offset, fmt::format("o{} call: {} has no o{} sub", name, file.string(), name)};
  }
  std::string where;
  for (const auto& dir : dirs)
    where += fmt::format("{}{}", where.empty() ? "" : ", ", dir.empty() ? "." : dir.string());
  throw BlockError{c.offset, fmt::format("o{} call: no o{} sub in this file and no {}.ngc in {} "
                                         "(--subroutine-path adds folders)",
                                         name, name, label, where)};
}

std::uint32_t Resolver::load(const Control& c, const std::string& file) {
  Expected<std::string> text = read_file(file);
  if (!text) throw BlockError{c.offset, text.error()};
  ParseResult parsed = parse(file, std::move(*text));
  for (const Diagnostic& d : parsed.diagnostics) {
    if (d.severity == Severity::kError)
      d_.error(d.file, d.location, d.message);
    else
      d_.warning(d.file, d.location, d.message);
  }
  if (!parsed.ok()) throw BlockError{c.offset, fmt::format("subroutine file {} has errors", file)};
  auto program = std::make_unique<Program>(std::move(parsed.program));
  const std::size_t errors = d_.error_count();
  const Program& ref = *program;
  add_source(ref, std::move(program));
  if (d_.error_count() > errors) throw BlockError{c.offset, fmt::format("subroutine file {} has errors", file)};
  return static_cast<std::uint32_t>(sources_.size() - 1);
}

const Word* Resolver::macro_call_word(const Block& b) const {
  for (const Word* w = p_->begin_words(b); w != p_->end_words(b); ++w) {
    if (w->letter == 'G' && w->is_literal() && w->value == 65) return w;
  }
  return nullptr;
}

void Resolver::call_macro(const Block& b, const Word& g65) {
  macro_b_ = true;
  std::array<double, kMacroLocals> arguments;
  arguments.fill(kVacant);
  std::optional<double> program, count;
  int ijk_set = 0, last_ijk = -1;
  for (const Word* w = p_->begin_words(b); w != p_->end_words(b); ++w) {
    if (w->letter == 'N') continue;
    if (w->offset < g65.offset) {
      throw BlockError{w->offset, fmt::format("{} before G65: every word after G65 is an argument, other words go "
                                              "in a block of their own",
                                              w->letter == '#' ? "an assignment" : std::string(1, w->letter))};
    }
    if (w == &g65) continue;
    if (w->letter == '#' || w->letter == 'G' || w->letter == 'O' || w->letter < 'A' || w->letter > 'Z') {
      throw BlockError{w->offset, fmt::format("{} in a G65 block: its words are P, L and the arguments",
                                              w->letter == '#' ? "an assignment" : std::string(1, w->letter))};
    }
    const std::optional<double> v = w->is_literal() ? std::optional<double>(w->value) : quoted(w->expr(), w->offset);
    if (w->letter == 'P' || w->letter == 'L') {
      if (!v) throw BlockError{w->offset, fmt::format("G65 {} is vacant", w->letter)};
      (w->letter == 'P' ? program : count) = *v;
      continue;
    }
    const int ijk = w->letter == 'I' ? 0 : w->letter == 'J' ? 1 : w->letter == 'K' ? 2 : -1;
    int local = kMacroArgument[w->letter - 'A'];
    if (ijk >= 0) {
      if (ijk <= last_ijk) ++ijk_set;
      last_ijk = ijk;
      if (ijk_set == 10) throw BlockError{w->offset, "G65 takes at most 10 sets of I J K arguments"};
      local = 4 + 3 * ijk_set + ijk;
    }
    if (v) arguments[local - 1] = *v;  // a later argument of the same variable wins (Fanuc)
  }
  if (!program) throw BlockError{g65.offset, "G65 needs P, the program number of the macro"};
  const double p = *program;
  if (!(p >= 0 && p <= kMaxProgramNumber) || p != std::floor(p)) {
    throw BlockError{g65.offset,
                     fmt::format("G65 P{}: a program number is a whole number from 0 to {}", p, kMaxProgramNumber)};
  }
  const double passes = count.value_or(1);
  if (!(passes >= 0 && passes <= 9999) || passes != std::floor(passes)) {
    throw BlockError{g65.offset, fmt::format("G65 L{}: the repeat count is a whole number from 0 to 9999", passes)};
  }
  const int number = static_cast<int>(p);
  const std::optional<std::uint32_t> start = program_start(number);
  if (!start) throw BlockError{g65.offset, no_program("G65", number)};
  const auto macros = std::count_if(stack_.begin(), stack_.end(), [](const CallFrame& f) { return f.macro; });
  if (macros >= kMacroCallDepth || static_cast<int>(stack_.size()) >= o_.max_subprogram_depth) {
    throw BlockError{g65.offset, fmt::format("G65 P{}: macro calls nested deeper than {} (Fanuc's limit; recursion "
                                             "that does not end?)",
                                             number, kMacroCallDepth)};
  }
  if (passes == 0) {
    ++pc_;
    return;
  }
  CallFrame f;
  f.macro = true;
  f.return_block = pc_ + 1;
  f.start_block = *start;
  f.remaining = static_cast<std::int64_t>(passes);
  f.program = number;
  f.arguments = arguments;
  for (int k = 0; k < kMacroLocals; ++k) {
    const auto local = params_.find(k + 1);
    if (local != params_.end()) f.caller_locals[k] = local->second;
  }
  set_macro_locals(arguments);
  stack_.push_back(std::move(f));
  pc_ = *start;
}

std::optional<std::uint32_t> Resolver::program_start(int number) const {
  const auto it = labels_.find(number);
  if (src_ != 0 || it == labels_.end()) return std::nullopt;
  return it->second + 1;
}

std::string Resolver::no_program(const char* call, int number) {
  return fmt::format("{} P{}: no program O{} / %{} in this file", call, number, number, number);
}

void Resolver::restore_locals(const std::array<std::optional<double>, kMacroLocals>& values) {
  for (int k = 0; k < kMacroLocals; ++k) {
    if (values[k])
      params_[k + 1] = *values[k];
    else
      params_.erase(k + 1);
  }
}

std::uint32_t Resolver::goto_target(const Control& c) {
  const double v = eval(c.label_expr);
  if (!(v >= 0 && v <= 99999) || v != std::floor(v)) {
    throw BlockError{c.keyword, fmt::format("GOTO {}: a sequence number is a whole number from 0 to 99999", v)};
  }
  const auto n = static_cast<std::uint32_t>(v);
  return numbered_block(n, pc_, c.keyword, fmt::format("GOTO {}", n));
}

std::uint32_t Resolver::numbered_block(std::uint32_t n, std::uint32_t from, std::uint32_t offset,
                                       const std::string& what) {
  Source& source = sources_[src_];
  if (source.program_of_block.empty()) index_sequence_numbers(source);
  const std::uint32_t program = source.program_of_block[from];
  const auto it = source.numbered.find(std::uint64_t{program} << 32 | n);
  if (it == source.numbered.end()) {
    throw BlockError{offset,
                     fmt::format("{}: no block N{} in this program (from line {})", what, n, p_->blocks[program].line)};
  }
  if (it->second == kNone) {
    std::vector<std::uint32_t> lines;
    for (std::uint32_t b = program; b < p_->blocks.size() && source.program_of_block[b] == program; ++b) {
      if (sequence_number(p_->blocks[b]) == n) lines.push_back(p_->blocks[b].line);
    }
    throw BlockError{offset, fmt::format("{}: N{} numbers more than one block of this program (lines {})", what, n,
                                         fmt::join(lines, ", "))};
  }
  const std::uint32_t target = it->second;
  if (const auto& loops = links().loop_of_block; !loops.empty() && loops[target] != kNone) {
    bool inside = false;
    for (std::uint32_t l = loops[from]; l != kNone && !inside; l = links().loop_of_control[l]) {
      inside = l == loops[target];
    }
    if (!inside) {
      throw BlockError{
          offset, fmt::format("{}: N{} (line {}) is inside the loop {} at line {}, and a jump may "
                              "leave a loop but not enter one",
                              what, n, p_->blocks[target].line, detail::control_name(*p_, p_->controls[loops[target]]),
                              p_->blocks[block_of(loops[target])].line)};
    }
  }
  return target;
}

std::optional<std::uint32_t> Resolver::sequence_number(const Block& b) const {
  const Word* w = p_->find_word(b, 'N');
  if (!w || !w->is_literal() || w->value < 0 || w->value > 99999 || w->value != std::floor(w->value)) return {};
  return static_cast<std::uint32_t>(w->value);
}

void Resolver::index_sequence_numbers(Source& source) const {
  std::uint32_t program = 0;
  source.program_of_block.resize(p_->blocks.size());
  for (std::uint32_t b = 0; b < p_->blocks.size(); ++b) {
    const Block& block = p_->blocks[b];
    if (block.flags & kProgramLabel) program = b;
    source.program_of_block[b] = program;
    if (block.flags & (kAfterEnd | kTrailer)) continue;
    if (const auto n = sequence_number(block)) {
      const auto [it, added] = source.numbered.try_emplace(std::uint64_t{program} << 32 | *n, b);
      if (!added) it->second = kNone;
    }
  }
}

}  // namespace ndcomp::nc::detail
