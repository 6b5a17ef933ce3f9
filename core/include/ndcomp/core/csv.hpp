#pragma once
/// Numeric tables (traces, logs, error files): a header of column names, then rows of numbers;
/// or, as a controller's logger writes them (LinuxCNC's halsampler), rows of numbers alone,
/// whose columns are then named `$1`, `$2`, ... Cells apart by commas, semicolons, tabs or runs
/// of spaces. Readers look columns up by name, so their order does not matter and unknown ones
/// are ignored.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ndcomp/core/diagnostic.hpp"

namespace ndcomp {

struct CsvTable {
  std::vector<std::string> columns;  ///< header names, trimmed, quotes removed
  std::vector<double> values;        ///< row-major; an empty cell is NaN
  std::vector<std::uint32_t> lines;  ///< source line of each row (for diagnostics)

  [[nodiscard]] std::size_t rows() const { return lines.size(); }
  /// Index of the column `name`, if present.
  [[nodiscard]] std::optional<std::size_t> column(std::string_view name) const;
  [[nodiscard]] double at(std::size_t row, std::size_t col) const { return values[row * columns.size() + col]; }
};

enum class Separator {
  comma,
  semicolon,
  tab,
  whitespace,  ///< runs of spaces and tabs, as halsampler writes
  detect,      ///< from the first line that is not blank: ';', else ',', else a tab, else spaces
};

struct CsvOptions {
  Separator separator = Separator::comma;
  bool header = true;             ///< false: every line is a row; the columns are `$1`, `$2`, ... of the first
  bool allow_empty_cells = true;  ///< empty cells read as NaN (axes a program does not use)
  std::size_t max_errors = 20;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

struct CsvResult {
  std::optional<CsvTable> table;
  std::vector<Diagnostic> diagnostics;
};

/// Reads CSV text. Every problem (no header, a duplicate or empty column name, a row with too
/// few or too many cells, a cell that is not a finite number) is a diagnostic with line and
/// column and the offending text; the table is returned only when there is none.
CsvResult parse_csv(const std::string& file, std::string_view text, const CsvOptions& options = {});

}  // namespace ndcomp
