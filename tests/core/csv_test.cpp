#include "ndcomp/core/csv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace ndcomp {
namespace {

std::string first_error(std::string_view text, const CsvOptions& o = {}) {
  const CsvResult r = parse_csv("t.csv", text, o);
  EXPECT_FALSE(r.table);
  return r.diagnostics.empty() ? "" : r.diagnostics[0].format();
}

TEST(Csv, ReadsColumnsByNameWithEmptyCellsAsNaN) {
  const CsvResult r = parse_csv("t.csv", "t, \"X_cmd\" ,C_cmd\r\n0,1.5,\r\n\r\n0.001,-2e-3,+4\r\n");
  ASSERT_TRUE(r.table) << r.diagnostics[0].format();
  const CsvTable& t = *r.table;
  EXPECT_EQ(t.columns, (std::vector<std::string>{"t", "X_cmd", "C_cmd"}));
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_EQ(*t.column("X_cmd"), 1u);
  EXPECT_FALSE(t.column("Y_cmd"));
  EXPECT_DOUBLE_EQ(t.at(0, 1), 1.5);
  EXPECT_TRUE(std::isnan(t.at(0, 2)));
  EXPECT_DOUBLE_EQ(t.at(1, 1), -0.002);
  EXPECT_DOUBLE_EQ(t.at(1, 2), 4);
  EXPECT_EQ(t.lines[1], 4u);  // the blank line 3 is skipped, lines still count
}

TEST(Csv, ByteOrderMarkIsNotPartOfTheFirstColumnsName) {
  const CsvResult r = parse_csv("t.csv", "\xEF\xBB\xBFt,X_cmd\n0,1\n");
  ASSERT_TRUE(r.table);
  EXPECT_EQ(r.table->columns[0], "t");
}

TEST(Csv, DuplicateColumnsOfAWideHeaderAreFound) {
  // 200,000 columns: the check was quadratic (over 60 s).
  std::string header = "t";
  for (int i = 1; i < 200000; ++i) header += ",c" + std::to_string(i);
  const std::size_t column = header.size() + 2;  // after the comma
  header += ",c77777\n";
  EXPECT_EQ(first_error(header + "0\n"),
            "t.csv:1:" + std::to_string(column) + ": error: column \"c77777\" appears twice in the header");
}

TEST(Csv, ErrorsNameLineColumnAndText) {
  EXPECT_EQ(first_error(""), "t.csv: error: no header line: the file is empty");
  EXPECT_EQ(first_error("t,X,X\n"), "t.csv:1:5: error: column \"X\" appears twice in the header");
  EXPECT_EQ(first_error("t,,X\n"), "t.csv:1:3: error: column 2 of the header has no name");
  EXPECT_EQ(first_error("t,X\n0,1\n1\n"), "t.csv:3:1: error: row has 1 cells, the header 2");
  EXPECT_EQ(first_error("t,X\n0,1,2\n"), "t.csv:2:1: error: row has 3 cells, the header 2");
  EXPECT_EQ(first_error("t,X\n0,abc\n"), "t.csv:2:3: error: column \"X\": \"abc\" is not a finite number");
  EXPECT_EQ(first_error("t,X\n0,nan\n"), "t.csv:2:3: error: column \"X\": \"nan\" is not a finite number");
  EXPECT_EQ(first_error("t,X\n0,1e400\n"), "t.csv:2:3: error: column \"X\": \"1e400\" is not a finite number");
  EXPECT_EQ(first_error("t,X\n0,1.5mm\n"), "t.csv:2:3: error: column \"X\": \"1.5mm\" is not a finite number");
  EXPECT_EQ(first_error(std::string_view("t,X\n0,\0\n", 8)), "t.csv:2:3: error: NUL byte in CSV text");
  CsvOptions strict;
  strict.allow_empty_cells = false;
  EXPECT_EQ(first_error("t,X\n0,\n", strict), "t.csv:2:3: error: empty cell in column \"X\"");
}

TEST(Csv, TheSeparatorIsTheFirstLinesAndALoggersRowsNeedNoHeader) {
  const CsvOptions detect{.separator = Separator::detect};
  for (const std::string_view text : {"t;X_cmd\n0;1.5\n", "\n t\tX_cmd\n0\t1.5\n", "t  X_cmd \n 0 1.5\n"}) {
    const CsvResult r = parse_csv("t.csv", text, detect);
    ASSERT_TRUE(r.table) << text;
    EXPECT_EQ(r.table->columns, (std::vector<std::string>{"t", "X_cmd"})) << text;
    EXPECT_EQ(r.table->at(0, 1), 1.5) << text;
  }
  // halsampler -t: the sample number, then the pins' values, spaces apart, a space at the end.
  const CsvResult r = parse_csv("run.log", "0 0.000000 -1.25 0 \n1 0.000025  -1.5 4 \r\n",
                                {.separator = Separator::detect, .header = false});
  ASSERT_TRUE(r.table) << r.diagnostics[0].format();
  EXPECT_EQ(r.table->columns, (std::vector<std::string>{"$1", "$2", "$3", "$4"}));
  ASSERT_EQ(r.table->rows(), 2u);
  EXPECT_EQ(r.table->at(1, 0), 1);
  EXPECT_EQ(r.table->at(1, 1), 0.000025);
  EXPECT_EQ(r.table->at(1, 2), -1.5);
  EXPECT_EQ(r.table->lines[0], 1u);  // the first row is a row, not a header
  // Its errors: a row's cells against the first row's, a gap it marks with "overrun".
  const CsvOptions logger{.separator = Separator::whitespace, .header = false};
  EXPECT_EQ(first_error("0 1 2\n1 1\n", logger), "t.csv:2:1: error: row has 2 cells, the first row 3");
  EXPECT_EQ(first_error("0 1 2\noverrun\n2 1 2\n", logger),
            "t.csv:2:1: error: column \"$1\": \"overrun\" is not a finite number (halsampler lost samples here: its "
            "FIFO was too shallow)");
  EXPECT_EQ(first_error("0 1  x2\n", logger), "t.csv:1:6: error: column \"$3\": \"x2\" is not a finite number");
  EXPECT_EQ(first_error(" \n", logger), "t.csv: error: no rows: the file is empty");
}

TEST(Csv, ErrorsAreBounded) {
  std::string text = "t,X\n";
  for (int i = 0; i < 10000; ++i) text += "0,bad\n";
  const CsvResult r = parse_csv("t.csv", text);
  EXPECT_EQ(r.diagnostics.size(), 21u);
}

TEST(Options, CsvRefusesOptionsItCannotUse) {
  EXPECT_EQ(CsvOptions{}.invalid(), std::nullopt);
  CsvOptions o;
  o.max_errors = 0;
  EXPECT_EQ(o.invalid(), "max_errors 0 should be >= 1");
  EXPECT_THROW((void)parse_csv("t.csv", "a\n1\n", o), std::invalid_argument);
}

}  // namespace
}  // namespace ndcomp
