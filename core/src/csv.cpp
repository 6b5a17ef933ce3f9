#include "ndcomp/core/csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_set>

#include "ndcomp/core/options.hpp"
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

char separator_of(Separator s) {
  switch (s) {
    case Separator::semicolon:
      return ';';
    case Separator::tab:
      return '\t';
    default:
      return ',';
  }
}

/// The separator a table's first line that is not blank shows.
Separator detected(std::string_view text) {
  std::string_view line = text.substr(0, text.find('\n'));
  while (trim(line).empty() && line.size() < text.size()) {
    text.remove_prefix(line.size() + 1);
    line = text.substr(0, text.find('\n'));
  }
  if (line.find(';') != std::string_view::npos) return Separator::semicolon;
  if (line.find(',') != std::string_view::npos) return Separator::comma;
  if (line.find('\t') != std::string_view::npos) return Separator::tab;
  return Separator::whitespace;
}

/// The cells of one line: their text and their columns (from 1).
class Cells {
 public:
  Cells(std::string_view row, Separator s)
      : row_(row), whitespace_(s == Separator::whitespace), sep_(separator_of(s)) {}
  /// The next cell, or false after the last.
  bool next(std::string_view& cell, std::uint32_t& column) {
    if (done_) return false;
    if (whitespace_) {
      while (pos_ < row_.size() && (is_blank(row_[pos_]) || row_[pos_] == '\r')) ++pos_;
      std::size_t end = pos_;
      while (end < row_.size() && !is_blank(row_[end]) && row_[end] != '\r') ++end;
      cell = row_.substr(pos_, end - pos_);
      column = static_cast<std::uint32_t>(pos_ + 1);
      pos_ = end;
      while (pos_ < row_.size() && (is_blank(row_[pos_]) || row_[pos_] == '\r')) ++pos_;
      done_ = pos_ >= row_.size();
      return true;
    }
    const std::size_t sep = row_.find(sep_, pos_);
    cell = trim(row_.substr(pos_, sep == std::string_view::npos ? sep : sep - pos_));
    column = static_cast<std::uint32_t>(pos_ + 1);
    done_ = sep == std::string_view::npos;
    pos_ = sep + 1;
    return true;
  }

 private:
  std::string_view row_;
  bool whitespace_;
  char sep_;
  std::size_t pos_ = 0;
  bool done_ = false;
};

}  // namespace

std::optional<std::size_t> CsvTable::column(std::string_view name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return i;
  }
  return std::nullopt;
}

CsvResult parse_csv(const std::string& file, std::string_view text, const CsvOptions& o) {
  require_valid(o, "CsvOptions");
  CsvResult result;
  Diagnostics d(file, o.max_errors);
  CsvTable t;
  std::size_t pos = text.starts_with(kUtf8Bom) ? kUtf8Bom.size() : 0;  // an editor's mark, not a column's name
  const Separator separator = o.separator == Separator::detect ? detected(text.substr(pos)) : o.separator;
  std::uint32_t line = 0;
  bool header = o.header;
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
    std::string_view cell;
    std::uint32_t column = 0;
    if (!o.header && t.columns.empty()) {  // a table without a header: its first row's cells name the columns
      for (Cells count(row, separator); count.next(cell, column);)
        t.columns.push_back(fmt::format("${}", t.columns.size() + 1));
    }
    std::size_t index = 0;
    const std::size_t first_value = t.values.size();
    bool bad_row = false;
    for (Cells cells(row, separator); cells.next(cell, column); ++index) {
      const SourceLocation at{line, column};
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
            d.error(at,
                    fmt::format("column \"{}\": \"{}\" is not a finite number{}", t.columns[index], shown(cell),
                                cell == "overrun" ? " (halsampler lost samples here: its FIFO was too shallow)" : ""));
            bad_row = true;
          }
        }
        t.values.push_back(v);
      }
    }
    if (header) {
      header = false;
      continue;
    }
    if (index != t.columns.size()) {
      d.error({line, 1}, fmt::format("row has {} cells, {} {}", index, o.header ? "the header" : "the first row",
                                     t.columns.size()));
      bad_row = true;
    }
    if (bad_row) {
      t.values.resize(first_value);
      continue;
    }
    t.lines.push_back(line);
  }
  if (t.columns.empty() && !d.saturated())
    d.error({}, o.header ? "no header line: the file is empty" : "no rows: the file is empty");
  result.diagnostics = d.items();
  if (!d.has_errors()) result.table = std::move(t);
  return result;
}

std::optional<std::string> CsvOptions::invalid() const {
  if (max_errors < 1) return out_of_range("max_errors", static_cast<double>(max_errors), ">= 1");
  return std::nullopt;
}

}  // namespace ndcomp
