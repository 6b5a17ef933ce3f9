// LinuxCNC tool table reader.
#include "ndcomp/parser/tool_table.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>

namespace ndcomp::nc {

Expected<std::vector<ToolEntry>> read_tool_table(const std::string& file, std::string_view text, double mm_per_unit) {
  std::vector<ToolEntry> tools;
  std::size_t line_start = 0;
  for (std::uint32_t line = 1; line_start < text.size(); ++line) {
    std::size_t end = text.find('\n', line_start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view row = text.substr(line_start, end - line_start);
    const auto at = [&](std::size_t column) { return fmt::format("{}:{}:{}", file, line, column + 1); };
    row = row.substr(0, row.find(';'));
    std::optional<ToolEntry> tool;
    for (std::size_t i = 0; i < row.size();) {
      if (row[i] == ' ' || row[i] == '\t' || row[i] == '\r') {
        ++i;
        continue;
      }
      const std::size_t start = i;
      const char letter = static_cast<char>(std::toupper(static_cast<unsigned char>(row[i++])));
      double value = 0;
      const auto r = std::from_chars(row.data() + i, row.data() + row.size(), value);
      if (letter < 'A' || letter > 'Z' || r.ec != std::errc() || !std::isfinite(value)) {
        return Error::at(at(start), {},
                         fmt::format("expected a letter and a number (T1, Z25.4), found '{}'",
                                     row.substr(start, std::min<std::size_t>(12, row.size() - start))));
      }
      i = static_cast<std::size_t>(r.ptr - row.data());
      if (letter == 'T') {
        if (value != std::floor(value) || value < 0 || value > 99999) {
          return Error::at(at(start), {}, fmt::format("tool number T{} is not a whole number from 0 to 99999", value));
        }
        tool = ToolEntry{static_cast<int>(value), 0.0};
      } else if (letter == 'Z') {
        if (!tool) return Error::at(at(start), {}, "Z before the tool's T");
        tool->z_offset_mm = value * mm_per_unit;
      }
    }
    if (tool) {
      for (const ToolEntry& t : tools) {
        if (t.number == tool->number) return Error::at(at(0), {}, fmt::format("tool {} listed twice", t.number));
      }
      tools.push_back(*tool);
    }
    line_start = end + 1;
  }
  return tools;
}

}  // namespace ndcomp::nc
