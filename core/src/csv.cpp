#include "ndcomp/core/csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_set>

#include "ndcomp/core/text.hpp"

namespace ndcomp {
namespace {

bool is_blank(char c) { return c == ' ' || c == '\t'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && (is_blank(s.back()) || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::string shown(std::string_view cell) {
  std::string s(cell.substr(0, 40));
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  }
  return cell.size() > 40 ? s + "..." : s;
}

}  // namespace

std::optional<std::size_t> CsvTable::column(std::string_view name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return i;
  }
  return std::nullopt;
}

CsvResult parse_csv(const std::string& file, std::string_view text, const CsvOptions& o) {
  CsvResult result;
  Diagnostics d(file, o.max_errors);
  CsvTable t;
  std::size_t pos = text.starts_with(kUtf8Bom) ? kUtf8Bom.size() : 0;  // an editor's mark, not a column's name
  std::uint32_t line = 0;
  bool header = true;
  std::unordered_set<std::string_view> names;  // of the header, for duplicates in linear time
  while (pos < text.size() && !d.saturated()) {
    const char* nl = static_cast<const char*>(std::memchr(text.data() + pos, '\n', text.size() - pos));
    const std::size_t eol = nl ? static_cast<std::size_t>(nl - text.data()) : text.size();
    const std::string_view row = text.substr(pos, eol - pos);
    ++line;
    pos = eol + 1;
    if (trim(row).empty()) continue;  // blank lines, also a trailing one
    if (const void* nul = std::memchr(row.data(), '\0', row.size())) {
      const auto col = static_cast<std::uint32_t>(static_cast<const char*>(nul) - row.data() + 1);
      d.error({line, col}, "NUL byte in CSV text");
      continue;
    }
    // Split at the separator.
    std::size_t start = 0, index = 0;
    const std::size_t first_value = t.values.size();
    bool bad_row = false;
    while (true) {
      const std::size_t sep = row.find(o.separator, start);
      const std::string_view raw = row.substr(start, sep == std::string_view::npos ? sep : sep - start);
      const SourceLocation at{line, static_cast<std::uint32_t>(start + 1)};
      std::string_view cell = trim(raw);
      if (header) {
        if (cell.size() >= 2 && cell.front() == '"' && cell.back() == '"') cell = cell.substr(1, cell.size() - 2);
        if (cell.empty()) {
          d.error(at, fmt::format("column {} of the header has no name", index + 1));
        } else if (!names.insert(cell).second) {
          d.error(at, fmt::format("column \"{}\" appears twice in the header", shown(cell)));
        }
        t.columns.emplace_back(cell);
      } else if (index < t.columns.size()) {
        double v = std::numeric_limits<double>::quiet_NaN();
        if (cell.empty()) {
          if (!o.allow_empty_cells) {
            d.error(at, fmt::format("empty cell in column \"{}\"", t.columns[index]));
            bad_row = true;
          }
        } else {
          const char* b = cell.data() + (cell.front() == '+' ? 1 : 0);
          const auto r = std::from_chars(b, cell.data() + cell.size(), v);
          if (r.ec != std::errc() || r.ptr != cell.data() + cell.size() || !std::isfinite(v)) {
            d.error(at, fmt::format("column \"{}\": \"{}\" is not a finite number", t.columns[index],
                                    shown(cell)));
            bad_row = true;
          }
        }
        t.values.push_back(v);
      }
      ++index;
      if (sep == std::string_view::npos) break;
      start = sep + 1;
    }
    if (header) {
      header = false;
      continue;
    }
    if (index != t.columns.size()) {
      d.error({line, 1}, fmt::format("row has {} cells, the header {}", index, t.columns.size()));
      bad_row = true;
    }
    if (bad_row) {
      t.values.resize(first_value);
      continue;
    }
    t.lines.push_back(line);
  }
  if (header && !d.saturated()) d.error({}, "no header line: the file is empty");
  result.diagnostics = d.items();
  if (!d.has_errors()) result.table = std::move(t);
  return result;
}

}  // namespace ndcomp
