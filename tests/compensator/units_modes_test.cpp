// compensate writes a program in inch (G20) or increments (G91) back in its own units and
// mode (issue 17, item 8): the same part programmed four ways is corrected alike, and what each
// corrected text makes the machine do, read back by the resolver, is what the compensator
// predicted and measured.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "ndcomp/compensator/compensate.hpp"
#include "test_support.hpp"
#include "writings.hpp"

namespace ndcomp::comp {
namespace {

/// The farthest two toolpaths' move ends lie apart [mm, rad]; infinite where they differ in moves.
double apart(const nc::Toolpath& a, const nc::Toolpath& b) {
  if (a.moves.size() != b.moves.size()) return INFINITY;
  double d = 0;
  for (std::size_t i = 0; i < a.moves.size(); ++i) {
    for (int k = 0; k < nc::kAxisCount; ++k) d = std::max(d, std::fabs(a.moves[i].end[k] - b.moves[i].end[k]));
  }
  return d;
}

TEST(CompensateUnits, InchAndIncrementalProgramsAreCorrectedInTheirOwnUnitsAndMode) {
  const Corrected mm = corrected(written({}));
  const Corrected mm_of_inch = corrected(written({false, false, true}));
  const Corrected inch = corrected(written({true, false, false}));
  const Corrected mm_increments = corrected(written({false, true, false}));
  const Corrected inch_increments = corrected(written({true, true, false}));
  ASSERT_GT(mm.c.best, 0u);
  struct Case {
    const char* name;
    Writing writing;
    const Corrected& got;
    const Corrected& twin;
    // How close its corrected moves come to the twin's [mm, rad]; infinite: the twin's words
    // are rounded otherwise (inch to 5 decimals, 0.25 um, mm to 6), the steps differ as much,
    // and only the figures are alike.
    double moves_apart;
  } cases[] = {
      {"G91", {false, true, false}, mm_increments, mm, 1e-9},
      {"G20", {true, false, false}, inch, mm_of_inch, INFINITY},
      {"G20 G91", {true, true, false}, inch_increments, inch, 1e-9},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.name);
    const Corrected& got = k.got;
    ASSERT_GT(got.c.best, 0u) << got.c.unchanged;
    EXPECT_TRUE(got.c.iterations[got.c.best].worse.empty());
    // The text takes the machine where the compensator predicted it would: to the last bit in
    // absolute words (scaled as the parser scales them), within the round-off of the sums of
    // increments under G91.
    if (k.writing.incremental) {
      EXPECT_LT(apart(got.read_back.tp(), got.c.toolpath), 1e-9);
    } else {
      EXPECT_EQ(apart(got.read_back.tp(), got.c.toolpath), 0.0);
    }
    // Corrected alike to its twin in another writing (measured: G20 ND MAX 0.0157935 mm,
    // its mm twin 0.0157951 mm).
    if (std::isfinite(k.moves_apart)) {
      EXPECT_LT(apart(got.read_back.tp(), k.twin.read_back.tp()), k.moves_apart);
    }
    const Iteration &a = got.c.iterations[got.c.best], &b = k.twin.c.iterations[k.twin.c.best];
    EXPECT_NEAR(a.nd_max, b.nd_max, 5e-6);
    EXPECT_NEAR(a.classic_max, b.classic_max, 5e-6);
    // Still in its own units and mode: the mode lines as they were, every word in inch where
    // the program is (the S-path's X lies beyond -79 mm, so within +-4 in), increments under
    // G91 (none beyond 3 mm after the first block).
    std::istringstream lines(got.text);
    std::string line;
    int contour = 0;
    while (std::getline(lines, line)) {
      if (line.rfind("G01", 0) != 0 || line.find("F1000") != std::string::npos || line.find("F39") != std::string::npos)
        continue;
      ++contour;
      std::smatch x;
      ASSERT_TRUE(std::regex_search(line, x, std::regex("X(-?[0-9.]+)"))) << line;
      const double v = std::stod(x[1].str());
      if (k.writing.incremental) {
        EXPECT_LT(std::fabs(v), k.writing.inch ? 0.12 : 3.0) << line;
      } else if (k.writing.inch) {
        EXPECT_LT(std::fabs(v), 4.0) << line;
      }
    }
    EXPECT_GE(contour, 120);
    EXPECT_NE(got.text.find(k.writing.inch ? "G20 G90" : "G21 G90"), std::string::npos);
    EXPECT_EQ(got.text.find("G91") != std::string::npos, k.writing.incremental);
  }
}

TEST(CompensateUnits, ARetractUnderG91StaysAlongItsAxisAndTheNextMoveReturns) {
  // Under G91 a block's increment counts from where the block before ended: after a corrected
  // point the retract "G00 Z10" still moves along Z alone (its X Y A B increments stay 0), and
  // the move after it is rewritten to end where it was programmed.
  const std::string text =
      "G21 G90 G94 G17\nG00 X0 Y0 Z-100 A10 B10\nG91\nG01 X10 Y2 F3000\nG01 X10 Y2.5\nG01 X10 Y1.5\nG00 Z10\nG00 X-30 "
      "Y-6\nM30\n";
  const test::Resolved original = test::run(text);
  ASSERT_TRUE(original.ok()) << original.messages();
  // The ND objective moves the point met at rest before the retract (writings.hpp).
  const Corrected c = corrected(text, true);
  ASSERT_GT(c.c.best, 0u);
  const std::string& out = c.text;
  const test::Resolved& back = c.read_back;
  ASSERT_TRUE(back.ok()) << back.messages();
  const auto& moves = back.tp().moves;
  ASSERT_GE(moves.size(), 3u);
  const nc::Move &feed = moves[moves.size() - 3], &retract = moves[moves.size() - 2], &last = moves.back();
  EXPECT_NE(feed.end[nc::kX], 30.0) << out;  // corrected
  for (const int a : {nc::kX, nc::kY, nc::kA, nc::kB}) EXPECT_EQ(retract.end[a], feed.end[a]) << out;
  for (int a = 0; a < nc::kAxisCount; ++a) EXPECT_NEAR(last.end[a], original.tp().moves.back().end[a], 1e-12) << out;
  EXPECT_LT(apart(back.tp(), c.c.toolpath), 1e-12) << out;
}

TEST(CompensateTools, AProgramUnderAToolLengthOffsetIsCorrectedInItsOwnCoordinates) {
  // The S-path for a 100 mm tool 1 from a tool table, under G43 H1: ab-table's Z (its table)
  // runs 100 mm below the program's Z, so the program's Z words are the shipped ones plus 100,
  // and the machine moves exactly as for the shipped program (G43 H1 after the header's G49).
  // Its correction is the same, and its corrected Z words are the shipped program's corrected ones plus 100.
  const std::string shipped = written({});
  std::string offset = "T1 M6\n";
  {
    std::istringstream in(shipped);
    std::string line;
    static const std::regex z("Z(-?[0-9.]+)");
    while (std::getline(in, line)) {
      std::smatch w;
      if (std::regex_search(line, w, z)) {
        line = w.prefix().str() + fmt::format("Z{:.4f}", std::stod(w[1].str()) + 100) + w.suffix().str();
      }
      offset += line + "\n";
      if (line.rfind("G21", 0) == 0) offset += "G43 H1\n";  // after the header's G49
    }
  }
  nc::ResolveOptions tools;
  tools.tool_table = {{1, 100.0}};
  tools.tool_offset_sign = kin::load_machine("ab-table").machine->z_away_sign;
  const Corrected a = corrected(shipped), b = corrected(offset, false, tools);
  ASSERT_GT(a.c.best, 0u);
  ASSERT_EQ(b.c.best, a.c.best);
  EXPECT_NEAR(b.c.iterations[b.c.best].nd_max, a.c.iterations[a.c.best].nd_max, 1e-9);
  EXPECT_NEAR(b.c.iterations[b.c.best].classic_max, a.c.iterations[a.c.best].classic_max, 1e-9);
  const auto& ma = a.read_back.tp().moves;
  const auto& mb = b.read_back.tp().moves;
  ASSERT_EQ(ma.size(), mb.size());
  double worst = 0;
  for (std::size_t i = 0; i < ma.size(); ++i) {
    for (int k = 0; k < nc::kAxisCount; ++k)
      worst = std::max(worst, std::fabs(mb[i].end[k] - ma[i].end[k] - (k == nc::kZ ? 100 : 0)));
  }
  EXPECT_LT(worst, 1e-9);
}

}  // namespace
}  // namespace ndcomp::comp
