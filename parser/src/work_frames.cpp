// Work frames: the work offsets, G92 and the tool length offset that place the program in the
// machine, and the frames the toolpath records.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "resolver.hpp"

namespace ndcomp::nc::detail {

AxisVector Resolver::origin() const {
  AxisVector o{};
  for (int i = 0; i < kAxisCount; ++i) o[i] = work_offsets_[work_offset_][i] + g92_[i];
  return o;
}

AxisVector Resolver::to_machine(const AxisVector& work) const {
  AxisVector m{};
  const AxisVector o = origin();
  for (int i = 0; i < kAxisCount; ++i) m[i] = work[i] + o[i];
  return m;
}

void Resolver::select_work_offset(int index) {
  const AxisVector machine = to_machine(pos_);
  if (static_cast<std::size_t>(index) >= work_offsets_.size()) work_offsets_.resize(index + 1);
  work_offset_ = index;
  reframe(machine);
}

double Resolver::tool_length(int number, std::uint32_t at) const {
  if (o_.tool_table.empty()) return 0.0;
  for (const ToolEntry& t : o_.tool_table) {
    if (t.number == number) return t.z_offset_mm;
  }
  throw BlockError{at, fmt::format("tool {} is not in the tool table", number)};
}

std::uint16_t Resolver::current_frame() {
  Frame f;
  f.origin = origin();
  f.work_offset = static_cast<std::uint16_t>(work_offset_);
  f.tool = static_cast<std::uint16_t>(std::clamp(tool_, 0, 65535));
  f.length_offset = static_cast<std::uint16_t>(std::clamp(length_offset_, 0, 65535));
  f.tool_length_mm = spindle_tool_mm_;
  if (!o_.tool_table.empty()) f.tool_offset_mm = tool_offset_z_ * o_.tool_offset_sign;  // H's length
  auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
  const Frame& last = tp_.frames.back();
  if (last.origin == f.origin && last.work_offset == f.work_offset && last.tool == f.tool &&
      last.length_offset == f.length_offset && same(last.tool_length_mm, f.tool_length_mm) &&
      same(last.tool_offset_mm, f.tool_offset_mm)) {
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

}  // namespace ndcomp::nc::detail
