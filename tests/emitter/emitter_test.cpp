// Emitter: untouched blocks byte-identical; edited blocks keep their style; inserted blocks.
#include "ndcomp/emitter/emitter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "test_support.hpp"

namespace ndcomp::emit {
namespace {

nc::Program program(const std::string& text) {
  nc::ParseResult r = nc::parse("t.nc", text);
  EXPECT_TRUE(r.ok());
  return std::move(r.program);
}

TEST(Emit, UneditedProgramIsByteIdentical) {
  const std::string text = "%\r\nO1 (x)\r\nN10 G01 X 1 0 Y-.5\r\n\r\n/ G0 Z5 ; c\r\n%\r\ntrailer";
  EXPECT_EQ(emit(program(text), ProgramEdit{}), text);
}

TEST(Emit, ByteOrderMarkAndClassicMacLineEndsAreKept) {
  // A BOM refused the file once ("unexpected"); CR-only line ends made it one block.
  const std::string bom = "\xEF\xBB\xBFG21 G90\nG1 X10 F100\n";
  const nc::Program a = program(bom);
  ASSERT_EQ(a.blocks.size(), 2u);
  EXPECT_EQ(emit(a, ProgramEdit{}), bom);
  const std::string cr = "G21 G90\rG1 X10 F100\rG1 Y5\r";
  const nc::Program b = program(cr);
  ASSERT_EQ(b.blocks.size(), 3u);
  EXPECT_EQ(b.blocks[2].line, 3u);
  EXPECT_EQ(emit(b, ProgramEdit{}), cr);
  // Inserted blocks end their lines as the program does.
  ProgramEdit e;
  e.insert_after(1, 1, {{'X', 11.0}});
  EXPECT_EQ(emit(b, e).find("G1 X10 F100\rG1 X11"), 0u + std::string("G21 G90\r").size());
}

TEST(Emit, EditedValuesKeepTheSourceNumberStyle) {
  const auto p = program("N10 G01 X10.500 Y-.25 Z3. A+1.0 F1000 (cut)\nG0 Z50\n");
  ProgramEdit e;
  e.set(0, 'X', 10.5126);
  e.set(0, 'Y', -0.3);
  e.set(0, 'Z', 3.2);
  e.set(0, 'A', 1.25);
  EXPECT_EQ(emit(p, e), "N10 G01 X10.513 Y-.30 Z3. A+1.3 F1000 (cut)\nG0 Z50\n");
}

TEST(Emit, MinimumDecimalsAddPrecision) {
  const auto p = program("G1 X10 Y3. F100\n");
  ProgramEdit e;
  e.set(0, 'X', 10.0004);
  e.set(0, 'Y', 3.4);
  EmitOptions o;
  o.min_decimals = 3;
  EXPECT_EQ(emit(p, e, o), "G1 X10.000 Y3.400 F100\n");
}

TEST(Emit, UnchangedValueKeepsItsOriginalText) {
  const auto p = program("G1 X 1 0 Y2 F100\n");
  ProgramEdit e;
  e.set(0, 'X', 10);
  e.set(0, 'Y', 2.4);  // rounds to the source's 0 decimals: the same text
  EXPECT_EQ(emit(p, e), "G1 X 1 0 Y2 F100\n");
}

TEST(Emit, NegativeZeroIsWrittenAsZero) {
  const auto p = program("G1 X1.000\n");
  ProgramEdit e;
  e.set(0, 'X', -0.0002);
  EXPECT_EQ(emit(p, e), "G1 X0.000\n");
}

TEST(Emit, MissingWordIsAddedInAxisOrderInTheProgramsStyle) {
  const auto p = program("G1 X1.0 Z2.0 F100\nG1 Y1.50\n");
  ProgramEdit e;
  e.set(0, 'Y', 2);
  e.set(0, 'B', -15);
  EXPECT_EQ(emit(p, e), "G1 X1.0 Y2.00 Z2.0 B-15.0000 F100\nG1 Y1.50\n");
}

TEST(Emit, CompactBlocksStayCompact) {
  const auto p = program("G1X1.0Y2.0\n");
  ProgramEdit e;
  e.set(0, 'Y', 2.5);
  e.set(0, 'Z', 1);
  EXPECT_EQ(emit(p, e), "G1X1.0Y2.5Z1.0000\n");
}

TEST(Emit, ExpressionWordBecomesALiteral) {
  const auto p = program("#1=2\nG1 X[#1*2] F100\nG1 X1.25\n");
  ProgramEdit e;
  e.set(1, 'X', 4.5);
  EXPECT_EQ(emit(p, e), "#1=2\nG1 X4.50 F100\nG1 X1.25\n");
}

TEST(Emit, InsertedBlocksAreMarkedAndFollowTheirModel) {
  const auto p = program("N10 G01 X10.500 Y-.25 F1000 (cut)\r\nN20 X11.000\r\n");
  ProgramEdit e;
  e.insert_after(0, 0, {{'X', 10.75}, {'Y', -0.2}});
  e.insert_after(0, 0, {{'X', 10.9}});
  EXPECT_EQ(emit(p, e),
            "N10 G01 X10.500 Y-.25 F1000 (cut)\r\n"
            "G01 X10.750 Y-.20 F1000 (ndcomp: inserted)\r\n"
            "G01 X10.900 Y-.25 F1000 (ndcomp: inserted)\r\n"
            "N20 X11.000\r\n");
}

TEST(Emit, HeaderCommentGoesAfterTheProgramStart) {
  const auto p = program("%\nO1234\nG0 X1\nM30\n%\n");
  EmitOptions o;
  o.header = {"ndcomp 0.1.0", "machine ab-table"};
  EXPECT_EQ(emit(p, ProgramEdit{}, o), "%\nO1234\n(ndcomp 0.1.0)\n(machine ab-table)\nG0 X1\nM30\n%\n");
  // A comment cannot nest: parentheses in the text would end it early.
  o.header = {"objective nd (tool tip only), gain 1"};
  const std::string text = emit(p, ProgramEdit{}, o);
  EXPECT_EQ(text, "%\nO1234\n(objective nd [tool tip only], gain 1)\nG0 X1\nM30\n%\n");
  EXPECT_TRUE(nc::parse("t.nc", text).ok());
}

TEST(Emit, EditedProgramReparsesToTheNewValues) {
  const auto p = program("G1 X1.000 Y2.000 F100\nG1 X3.000\n");
  ProgramEdit e;
  e.set(1, 'X', 3.1234);
  e.set(1, 'Y', 2.5);
  const auto again = nc::parse("t2.nc", emit(p, e));
  ASSERT_TRUE(again.ok());
  const auto r = nc::resolve(again.program);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r.toolpath.moves[1].end[nc::kX], 3.123);
  EXPECT_DOUBLE_EQ(r.toolpath.moves[1].end[nc::kY], 2.5);
}

TEST(AxisWord, WritesAnInternalValueAsItsBlockReadsIt) {
  nc::Move mm, inch, incremental, both;
  inch.flags = nc::kInch;
  incremental.flags = nc::kIncremental;
  both.flags = nc::kInch | nc::kIncremental;
  auto expect_word = [](const WordValue& w, char letter, double value) {
    EXPECT_EQ(w.letter, letter);
    EXPECT_NEAR(w.value, value, 1e-12) << letter;
  };
  expect_word(axis_word(mm, nc::kX, 25.4, 3), 'X', 25.4);
  expect_word(axis_word(inch, nc::kX, 25.4, 3), 'X', 1);
  expect_word(axis_word(incremental, nc::kY, 12, 10), 'Y', 2);
  expect_word(axis_word(both, nc::kZ, 50.8, 25.4), 'Z', 1);
  expect_word(axis_word(mm, nc::kA, std::acos(-1.0) / 2, 0), 'A', 90);
  expect_word(axis_word(inch, nc::kC, -std::acos(-1.0), 0), 'C', -180);  // degrees under G20 too
  expect_word(axis_word(incremental, nc::kB, 0.5, 0.25), 'B', 0.25 * 180 / std::acos(-1.0));
  // As the written word takes the axis: rounded to the style's decimals, in the block's units.
  const NumberStyle four = number_style("X1.0000");
  EXPECT_NEAR(written_target(inch, nc::kX, 25.40004, 0, four), 25.4, 1e-12);  // 1.0000016 in -> 1.0000
  EXPECT_NEAR(written_target(incremental, nc::kY, 12.00004, 10, four), 12, 1e-12);
  EXPECT_NEAR(written_target(mm, nc::kY, 12.00006, 10, four), 12.0001, 1e-12);
  expect_word(inverse_time_word(0.5), 'F', 30);
  EXPECT_NEAR(written_inverse_time(0.50001, number_style("F30.0")), 0.5, 1e-12);  // 30.0006 -> 30.0
}

TEST(EditableMoves, OnlyALineOrRapidThatIsItsBlocksOneMove) {
  const auto r = test::good(
      "G21 G90 G17\n"        // 0
      "G0 X0 Y0 Z5\n"        // 1: rapid
      "G1 Z-1 F100\n"        // 2: line
      "G2 X10 Y0 I5 J0\n"    // 3: arc
      "G0 Z5\n"              // 4
      "G81 X20 Y0 Z-2 R1\n"  // 5: a canned cycle, several moves
      "G80\n"
      "G1 @5 ^90\n"   // 7: polar
      "G91 G1 X1\n"   // 8: incremental, the frame of the move before
      "G55 X1\n"      // 9: incremental into another frame
      "G90 G54 X0\n"  // 10
      "M30\n");
  const auto editable = editable_moves(r.parsed.program, r.tp());
  std::vector<std::uint32_t> editable_blocks, other_blocks;
  for (std::size_t j = 0; j < r.tp().moves.size(); ++j) {
    (editable[j] ? editable_blocks : other_blocks).push_back(r.tp().moves[j].block);
  }
  EXPECT_EQ(editable_blocks, (std::vector<std::uint32_t>{1, 2, 4, 8, 10}));
  EXPECT_EQ(other_blocks.front(), 3U);  // the arc, then the cycle's moves, the polar move, G55
  EXPECT_EQ(std::count(other_blocks.begin(), other_blocks.end(), 5U), 4);  // over, down to R, drill, back to R
  EXPECT_EQ(std::count(other_blocks.begin(), other_blocks.end(), 7U), 1);
  EXPECT_EQ(std::count(other_blocks.begin(), other_blocks.end(), 9U), 1);
}

TEST(CopyOnlyMoves, ABlockWhoseCopyWouldDoMoreThanMoveIsNotCopied) {
  const auto p = program(
      "N10 G01 G90 X1 Y2 F100\nG1 X1 M3\nG4 P1\nG1 X1 S1000\nG43 H1 Z5\nG64 P0.01 X1\nG64 X1\nG93 G1 X1 F2\n"
      "G1 X#1\n");
  std::vector<bool> copied;
  for (const nc::Block& b : p.blocks) copied.push_back(copy_only_moves(p, b));
  EXPECT_EQ(copied, (std::vector<bool>{true, false, false, false, false, false, true, true, true}));
}

TEST(FormatNumber, Styles) {
  EXPECT_EQ(format_number(1.5, number_style("X1.000")), "1.500");
  EXPECT_EQ(format_number(-0.5, number_style("X-.5")), "-.5");
  EXPECT_EQ(format_number(12.0, number_style("X10.")), "12.");
  EXPECT_EQ(format_number(12.4, number_style("X10")), "12");
  EXPECT_EQ(format_number(0.25, number_style("X+.75")), "+.25");
  EXPECT_EQ(format_number(-0.00004, number_style("X1.0000")), "0.0000");
}

TEST(Options, EmitRefusesOptionsItCannotUse) {
  EXPECT_EQ(EmitOptions{}.invalid(), std::nullopt);
  EmitOptions o;
  o.min_decimals = 10;
  EXPECT_EQ(o.invalid(), "min_decimals 10 should be in [0, 9]");
  EXPECT_THROW((void)emit(program("G0 X1\n"), ProgramEdit{}, o), std::invalid_argument);
}

}  // namespace
}  // namespace ndcomp::emit
