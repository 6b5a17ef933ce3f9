// Resolver: modal state, units, distance modes, offsets, feeds, subprograms, parameters.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "ndcomp/core/units.hpp"
#include "test_support.hpp"

namespace ndcomp::nc {
namespace {

using test::run;
constexpr double kTol = 1e-9;

using test::first_error;
using test::good;

TEST(Resolve, AbsoluteAndIncrementalMoves) {
  const auto r = good("G90 G1 X10 Y5 F600\nG91 X1 Y-1\nG0 Z2\n");
  ASSERT_EQ(r.tp().moves.size(), 3u);
  EXPECT_NEAR(r.tp().moves[1].end[kX], 11, kTol);
  EXPECT_NEAR(r.tp().moves[1].end[kY], 4, kTol);
  EXPECT_EQ(r.tp().moves[2].kind, MoveKind::kRapid);
  EXPECT_NEAR(r.tp().moves[2].end[kZ], 2, kTol);
  EXPECT_NEAR(r.tp().moves[0].feed, 10.0, kTol);  // 600 mm/min = 10 mm/s
}

TEST(Resolve, InchScalesLinearWordsButNeverRotaryWords) {
  // FreeCAD PR #18103 fixed exactly this: rotary words get no inch factor.
  const auto r = good("G20\nG1 X1 A90 F10\nG21 X1\n");  // F before G20 in one block would be mm/min
  EXPECT_NEAR(r.tp().moves[0].end[kX], 25.4, kTol);
  EXPECT_NEAR(r.tp().moves[0].end[kA], std::numbers::pi / 2, kTol);
  EXPECT_NEAR(r.tp().moves[0].feed, 25.4 * 10 / 60, kTol);
  EXPECT_NEAR(r.tp().moves[1].end[kX], 1, kTol);  // units switch mid-program
}

TEST(Resolve, IncrementalRotaryMoves) {
  const auto r = good("G91 G1 B15 F100\nB15\nB-45\n");
  EXPECT_NEAR(units::rad_to_deg(r.tp().moves[2].end[kB]), -15, 1e-9);
}

TEST(Resolve, IntegerUnitsAreLeastIncrements) {
  ResolveOptions o;
  o.integer_unit = 0.001;
  const auto r = good("G1 X1500 Y2. Z.5 F100\n", o);
  EXPECT_NEAR(r.tp().moves[0].end[kX], 1.5, kTol);
  EXPECT_NEAR(r.tp().moves[0].end[kY], 2.0, kTol);
  EXPECT_NEAR(r.tp().moves[0].end[kZ], 0.5, kTol);
}

TEST(Resolve, InverseTimeNeedsFOnEveryFeedBlock) {
  const auto r = good("G93 G1 X10 A5 F30\nX20 F60\nG0 X0\n");
  EXPECT_EQ(r.tp().moves[0].feed_mode, FeedMode::kInverseTime);
  EXPECT_NEAR(r.tp().moves[1].feed, 1.0, kTol);  // F60 = 1/min... stored per second
  EXPECT_EQ(first_error("G93 G1 X10 F30\nX20\n"),
            "test.nc:2:1: error: G01 under G93 inverse time needs F in the block");
}

TEST(Resolve, FeedModeChangeForgetsTheFeed) {
  EXPECT_EQ(first_error("G94 G1 X1 F100\nG93 G1 X2 F2\nG94 X3\n"),
            "test.nc:3:5: error: G01 with no feed rate: program F");
}

TEST(Resolve, WorkOffsetsG10AndG92AndG53) {
  const auto r = good(
      "G10 L2 P2 X100 Y50\n"
      "G55 G0 X0 Y0\n"  // machine 100, 50
      "G92 X10\n"       // the current point is now X10
      "G0 X20\n"        // machine 110
      "G53 G0 X0\n"     // machine 0 -> work X = 0 - (100 + (-10)) = -90
      "G92.1\n"
      "G0 X0\n");  // machine 100
  const auto& m = r.tp().moves;
  ASSERT_EQ(m.size(), 4u);
  EXPECT_NEAR(m[0].end[kX], 0, kTol);
  EXPECT_NEAR(r.tp().frames[m[0].frame].origin[kX], 100, kTol);
  EXPECT_NEAR(m[1].end[kX], 20, kTol);
  EXPECT_NEAR(r.tp().frames[m[1].frame].origin[kX], 90, kTol);
  EXPECT_NEAR(m[2].end[kX], -90, kTol);
  EXPECT_TRUE(m[2].flags & kMachineCoords);
  EXPECT_NEAR(m[3].end[kX], 0, kTol);
  EXPECT_NEAR(r.tp().frames[m[3].frame].origin[kX], 100, kTol);
}

TEST(Resolve, G28GoesThroughTheIntermediatePointToHome) {
  const auto r = good("G10 L2 P1 Z-50\nG0 X5 Y5 Z5\nG28 Z10\n");
  const auto& m = r.tp().moves;
  ASSERT_EQ(m.size(), 3u);
  EXPECT_NEAR(m[1].end[kZ], 10, kTol);
  EXPECT_NEAR(m[2].end[kZ], 50, kTol);  // machine 0 in a frame whose origin is -50
  EXPECT_NEAR(m[2].end[kX], 5, kTol);   // only the named axes go home
}

TEST(Resolve, ToolLengthAndRtcpState) {
  const auto r = good("T3 M6\nG43 H3 G0 Z50\nG43.4 H3 G1 X1 F100\nG49 G0 Z100\n");
  const auto& m = r.tp().moves;
  EXPECT_EQ(m[0].tool_length, ToolLength::kLength);
  EXPECT_EQ(m[1].tool_length, ToolLength::kRtcp);
  EXPECT_EQ(m[2].tool_length, ToolLength::kOff);
  EXPECT_EQ(r.tp().frames[m[1].frame].length_offset, 3);
  EXPECT_EQ(r.tp().frames[m[1].frame].tool, 3);
}

TEST(Resolve, DwellTakesPSeconds) {
  const auto r = good("G4 P1.5\n");
  ASSERT_EQ(r.tp().moves.size(), 1u);
  EXPECT_EQ(r.tp().moves[0].kind, MoveKind::kDwell);
  EXPECT_DOUBLE_EQ(r.tp().moves[0].feed, 1.5);
}

TEST(Resolve, ParametersAndExpressions) {
  const auto r = good(
      "#1 = 3\n#2 = [#1 * 2 + 1]\n#[#1 + 1] = 4\n"
      "G1 X#2 Y[#4 MOD 3] Z[SQRT[16] + ABS[-1]] A[ATAN[1]/[1]] B[FIX[2.7] + FUP[0.2]] F100\n"
      "#1 = 10 X#1\n");  // values on a line are read before its assignments take effect
  const auto& m = r.tp().moves;
  EXPECT_NEAR(m[0].end[kX], 7, kTol);
  EXPECT_NEAR(m[0].end[kY], 1, kTol);
  EXPECT_NEAR(m[0].end[kZ], 5, kTol);
  EXPECT_NEAR(units::rad_to_deg(m[0].end[kA]), 45, 1e-9);
  EXPECT_NEAR(units::rad_to_deg(m[0].end[kB]), 3, 1e-9);
  EXPECT_NEAR(m[1].end[kX], 3, kTol);
}

TEST(Resolve, SubprogramCallsWithRepeatCount) {
  const auto r = good(
      "%1\nG91 G0 X0\nM98 P10 L3\nM30\n"
      "%10\nG0 X1\nM98 P20\nM99\n"
      "%20\nG0 Y1\nM99\n");
  const auto& m = r.tp().moves;
  ASSERT_EQ(m.size(), 7u);
  EXPECT_NEAR(m.back().end[kX], 3, kTol);
  EXPECT_NEAR(m.back().end[kY], 3, kTol);
  EXPECT_EQ(r.parsed.program.blocks[m[1].block].line, 6u);  // moves keep their source block
}

TEST(Resolve, RecursionIsBounded) {
  EXPECT_EQ(first_error("M98 P1\nM30\nO1\nM98 P1\nM99\n"),
            "test.nc:4:1: error: M98 P1: subprograms nested deeper than 16 (recursion?)");
}

TEST(Resolve, EndlessLoopsAreBoundedAtTheOutermostCall) {
  ResolveOptions o;
  o.max_executed_blocks = 10000;
  EXPECT_EQ(first_error("M98 P1 L99999999\nM30\nO1\nG0 X1\nM99\n", o),
            "test.nc:1:1: error: more than 10000 blocks executed: an endless loop or subprogram recursion?");
  // 16 nested calls of 9999 repeats each, no move at all: 9999^16 blocks (it seemed to hang).
  std::string nested = "G21 G90\nM98 P1 L9999\nM30\n";
  for (int k = 1; k < 16; ++k) nested += fmt::format("O{}\nM98 P{} L9999\nM99\n", k, k + 1);
  nested += "O16\n#1=[#1+1]\nM99\n";
  EXPECT_EQ(first_error(nested, o),
            "test.nc:2:1: error: more than 10000 blocks executed: an endless loop or subprogram recursion?");
  EXPECT_EQ(ResolveOptions{}.max_executed_blocks, 100'000'000u);
}

TEST(Resolve, ExpansionIsBoundedInMovesAtTheCallThatRepeats) {
  ResolveOptions o;
  o.max_moves = 1000;
  const test::Resolved repeat = run("G21 G90 G94 F100\nM98 P100 L99999999\nM30\nO100\nG91 G1 X0.001\nM99\n", o);
  EXPECT_FALSE(repeat.ok());
  EXPECT_EQ(repeat.messages(),
            "test.nc:2:1: error: the program expands to more than 1000 moves (loops, subprogram "
            "repeats or canned-cycle pecks; reached at line 5); --max-moves raises the bound\n");
  EXPECT_LE(repeat.resolved.toolpath.moves.size(), 1000u);
  // 10^9 pecks in one block: told at the block, before the pecks outgrow memory.
  EXPECT_EQ(first_error("G21 G90 G0 Z5\nG83 X5 Y5 Z-1000 R1 Q0.000001 F100\nM30\n", o),
            "test.nc:2:1: error: the program expands to more than 1000 moves (loops, subprogram repeats or "
            "canned-cycle pecks); --max-moves raises the bound");
  // Exactly at the bound is fine.
  o.max_moves = 3;
  EXPECT_TRUE(run("G0 X1\nG0 X2\nG0 X3\n", o).ok());
  EXPECT_FALSE(run("G0 X1\nG0 X2\nG0 X3\nG0 X4\n", o).ok());
  EXPECT_EQ(ResolveOptions{}.max_moves, 10'000'000u);
}

TEST(Resolve, ModalGroupConflicts) {
  EXPECT_EQ(first_error("G0 G1 X1\n"), "test.nc:1:4: error: G00 and G01 are in the same modal group");
  EXPECT_EQ(first_error("G90 G91 X1\n"), "test.nc:1:5: error: G90 and G91 are in the same modal group");
  EXPECT_EQ(first_error("G1 X1 X2 F1\n"), "test.nc:1:7: error: word X appears twice in the block (first at column 4)");
  EXPECT_EQ(first_error("G92 G1 X1 F1\n"), "test.nc:1:1: error: G92 and G01 both use the axis words of the block");
  EXPECT_EQ(first_error("M3 M5\n"), "test.nc:1:4: error: M3 and M5 are in the same modal group");
}

TEST(Resolve, FanucSafetyLineIsAccepted) {
  // G80 is Fanuc's group 09, so it may stand with G00 in a safe-start block.
  const auto r = good("G00 G17 G21 G40 G49 G80 G90\nX1\n");
  EXPECT_EQ(r.tp().moves[0].kind, MoveKind::kRapid);
}

TEST(Resolve, UnsupportedCodesAreRefusedByName) {
  EXPECT_EQ(first_error("G41 D1 G1 X1 F1\n"),
            "test.nc:1:1: error: G41: cutter radius compensation G41/G42 (G41.1/G42.1) is not supported; "
            "program the tool centre path");
  EXPECT_NE(first_error("G87 Z-1 R1 F10\n").find("boring cycles"), std::string::npos);
  EXPECT_NE(first_error("G68.2 X0 Y0 Z0 I0 J45 K0\n").find("tilted working plane"), std::string::npos);
  EXPECT_EQ(first_error("G1 U1 F1\n"),
            "test.nc:1:4: error: U axis words are not supported (ndcomp machines have X Y Z A B C)");
  EXPECT_EQ(first_error("G7.3\n"), "test.nc:1:1: error: G07.3 is not a G code of this dialect");
}

/// End points of the moves as (kind letter, drilling-axis value) pairs, for cycle checks.
std::string trace(const test::Resolved& r, int axis) {
  std::string out;
  for (const auto& m : r.tp().moves) {
    out += "RLCCD"[static_cast<int>(m.kind)];
    out += fmt::format("{:g} ", std::round(m.end[axis] * 1e6) / 1e6);
  }
  return out;
}

TEST(Resolve, CannedCycleG83PecksOutToR) {
  // Start Z10, R2, bottom -5, Q2.5: pecks at -0.5 and -3 out to R, then the bottom; G98 clears to 10.
  const auto r = good("G0 X0 Y0 Z10\nG98 G83 X5 Y5 Z-5 R2 Q2.5 F100\nG80\n");
  EXPECT_EQ(trace(r, kZ), "R10 R10 R2 L-0.5 R2 R-0.246 L-3 R2 R-2.746 L-5 R10 ");
  EXPECT_NEAR(r.tp().moves[1].end[kX], 5, kTol);
}

TEST(Resolve, CannedCycleG99InG18DrillsAlongY) {
  // G18: the drilling axis is Y, the hole position Z and X; G99 returns to R.
  const auto r = good("G0 X0 Y20 Z0\nG18 G99 G81 X3 Z4 Y-6 R1 F100\nX6\nG80\n");
  EXPECT_EQ(trace(r, kY), "R20 R20 R1 L-6 R1 R1 L-6 R1 ");
  EXPECT_NEAR(r.tp().moves[5].end[kX], 6, kTol);  // the modal cycle repeats at the next point
  EXPECT_NEAR(r.tp().moves[5].end[kZ], 4, kTol);
}

TEST(Resolve, CannedCycleIncrementalRepeatsAndDwell) {
  // G91: R from the current height (10 - 4 = 6), bottom from R (6 - 3 = 3); L3 holes 10 mm apart.
  const auto r = good("G0 X0 Z10\nG91 G98 G82 X10 R-4 Z-3 P0.5 L3 F100\nG90 G80\n");
  EXPECT_EQ(trace(r, kZ), "R10 R10 R6 L3 D3 R10 R10 R6 L3 D3 R10 R10 R6 L3 D3 R10 ");
  EXPECT_NEAR(r.tp().moves.back().end[kX], 30, kTol);
  EXPECT_DOUBLE_EQ(r.tp().moves[4].feed, 0.5);
}

TEST(Resolve, MotionCodeCancelsTheCycle) {
  const auto r = good("G0 Z10\nG98 G81 X1 Z-1 R2 F100\nG0 X5\n");
  EXPECT_EQ(r.tp().moves.back().kind, MoveKind::kRapid);
  EXPECT_NEAR(r.tp().moves.back().end[kZ], 10, kTol);  // a plain rapid, no drilling
}

TEST(Resolve, CyclesReturnToRUntilG98AsLinuxCncStarts) {
  const std::string program = "G0 Z10\nG81 X1 Z-1 R2 F100\n";
  EXPECT_NEAR(good(program).tp().moves.back().end[kZ], 2, kTol);
  ResolveOptions fanuc;
  fanuc.g99_at_start = false;  // Fanuc and HNC-8 start in G98
  EXPECT_NEAR(good(program, fanuc).tp().moves.back().end[kZ], 10, kTol);
}

TEST(Resolve, ExactStopFlagsAndPerRevolutionFeed) {
  const auto r = good("G95 G1 X1 F0.1\nG9 X2\nX3\nG61 X4\nG64 X5\n");
  const auto& m = r.tp().moves;
  EXPECT_EQ(m[0].feed_mode, FeedMode::kPerRevolution);
  EXPECT_DOUBLE_EQ(m[0].feed, 0.1);  // mm/rev, not per second
  EXPECT_FALSE(m[0].flags & kExactStop);
  EXPECT_TRUE(m[1].flags & kExactStop);  // G09: this block only
  EXPECT_FALSE(m[2].flags & kExactStop);
  EXPECT_TRUE(m[3].flags & kExactStop);  // G61: modal
  EXPECT_FALSE(m[4].flags & kExactStop);
}

TEST(Resolve, G92SuspendRestoreAndG10L20) {
  const auto r = good(
      "G0 X10\n"
      "G92 X0\n"  // origin +10
      "G0 X5\n"   // machine 15
      "G92.2\n"   // suspended: the same point reads X15
      "G0 X20\n"  // machine 20
      "G92.3\n"   // restored: machine 20 reads X10
      "G0 X11\n"  // machine 21
      "G92.1\n"
      "G10 L20 P1 X100\n"  // G54 so that the current point (machine 21) reads X100
      "G0 X101\n");        // machine 22
  const auto& m = r.tp().moves;
  ASSERT_EQ(m.size(), 5u);
  auto machine = [&](const Move& mv) { return mv.end[kX] + r.tp().frames[mv.frame].origin[kX]; };
  EXPECT_NEAR(machine(m[1]), 15, kTol);
  EXPECT_NEAR(m[2].end[kX], 20, kTol);
  EXPECT_NEAR(machine(m[2]), 20, kTol);
  EXPECT_NEAR(machine(m[3]), 21, kTol);
  EXPECT_NEAR(r.tp().frames[m[4].frame].origin[kX], -79, kTol);
  EXPECT_NEAR(machine(m[4]), 22, kTol);
}

TEST(Resolve, AcceptedCodesWithoutPathEffect) {
  // Look-ahead (G05.1 Q1, G08 P1) and spindle speed modes change nothing of the path.
  const auto r = good("G05.1 Q1\nG08 P1\nG96 S200\nG97 S3000 M3\nG1 X1 F100\n");
  ASSERT_EQ(r.tp().moves.size(), 1u);
  EXPECT_NEAR(r.tp().moves[0].end[kX], 1, kTol);
  EXPECT_EQ(r.messages(), "");  // not even a warning: Q1 and P1 switch look-ahead on
}

TEST(Resolve, G30AndAdditionalWorkOffsets) {
  const auto r = good("G10 L2 P7 X-100\nG54.1 P1 G0 X0\nG30\n");
  const auto& m = r.tp().moves;
  EXPECT_NEAR(r.tp().frames[m[0].frame].origin[kX], -100, kTol);
  EXPECT_EQ(r.tp().frames[m[0].frame].work_offset, 7);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_NEAR(m[1].end[kX], 0, kTol);    // the intermediate point, here where the tool is
  EXPECT_NEAR(m[2].end[kX], 100, kTol);  // the G30 point is machine 0
}

TEST(Resolve, M99InTheMainProgramEndsItWithAWarning) {
  const auto r = good("G0 X1\nM99\nG0 X2\n");
  EXPECT_EQ(r.tp().moves.size(), 1u);
  EXPECT_NE(r.messages().find("warning: M99 in the main program"), std::string::npos);
}

TEST(Resolve, UnusedWordsAreWarnedAbout) {
  const auto r = good("G1 X1 F100 Q3\n");
  EXPECT_EQ(r.messages(), "test.nc:1:12: warning: Q word has no effect in this block\n");
}

TEST(Resolve, BlockDeleteSwitch) {
  EXPECT_EQ(good("/G0 X1\nG0 Y1\n").tp().moves.size(), 1u);
  ResolveOptions o;
  o.block_delete = false;
  EXPECT_EQ(good("/G0 X1\nG0 Y1\n", o).tp().moves.size(), 2u);
}

TEST(Resolve, StopCodesMarkThePreviousMove) {
  const auto r = good("G1 X1 F100\nM0\nG1 X2\nM30\n");
  EXPECT_TRUE(r.tp().moves[0].flags & kStopAfter);
  EXPECT_TRUE(r.tp().moves[1].flags & kStopAfter);
}

TEST(Resolve, BlocksAfterProgramEndAreNotExecuted) {
  const auto r = good("G0 X1\nM30\nG0 X2\n");
  EXPECT_EQ(r.tp().moves.size(), 1u);
}

TEST(Resolve, LinuxCncSwitchableKinematicsAreRtcpOnAndOff) {
  // M428 (LinuxCNC's tool-tip kinematics, as its five-axis sims remap it) and M429 (identity,
  // the mode at start); G43.4/G49 as before; a mode is never guessed from another code.
  const test::Resolved r = test::run(
      "G21 G90 G94\nG0 X0 Y0 Z5\nG1 Z0 F100\nM428\nG1 X10 C90\nM429\nG1 X0\n"
      "G43.4 H1\nG1 X5\nM429\nG1 X6\nG49\nG1 X7\nM30\n");
  ASSERT_TRUE(r.ok()) << r.messages();
  const auto& moves = r.tp().moves;
  ASSERT_EQ(moves.size(), 7u);
  const ToolLength expected[] = {ToolLength::kOff,  ToolLength::kOff,  ToolLength::kRtcp, ToolLength::kOff,
                                 ToolLength::kRtcp, ToolLength::kRtcp, ToolLength::kOff};
  for (std::size_t i = 0; i < moves.size(); ++i) EXPECT_EQ(moves[i].tool_length, expected[i]) << i;
  EXPECT_EQ(r.messages(), "");
}

TEST(Resolve, ADialectMapsItsOwnKinematicCodesAndUnknownCodesAreWarnedAbout) {
  ResolveOptions o;
  o.kinematic_codes.push_back({128, true});
  o.kinematic_codes.push_back({129, false});
  const std::string text = "G0 X0 Y0 Z5\nM128\nG1 X1 F100\nM129\nG1 X2\nM62 P1\nM140\nG1 X3\nM30\n";
  const test::Resolved r = test::run(text, o);
  ASSERT_TRUE(r.ok()) << r.messages();
  const auto& moves = r.tp().moves;
  ASSERT_EQ(moves.size(), 4u);
  EXPECT_EQ(moves[1].tool_length, ToolLength::kRtcp);
  EXPECT_EQ(moves[2].tool_length, ToolLength::kOff);
  EXPECT_EQ(moves[3].tool_length, ToolLength::kOff);
  // M62 P1 (a LinuxCNC output) is known and takes its P; M140 is no code of the dialect.
  EXPECT_EQ(r.messages(),
            "test.nc:7:1: warning: M140 is not a code of this dialect: taken as a machine "
            "function that stops the motion, the kinematic mode unchanged (a machine file's "
            "[dialect] table maps RTCP codes)\n");
  // Without the mapping M128 is such a code too, and the motion stays in axis coordinates.
  const test::Resolved plain = test::run(text);
  ASSERT_TRUE(plain.ok()) << plain.messages();
  EXPECT_EQ(plain.tp().moves[1].tool_length, ToolLength::kOff);
  EXPECT_NE(plain.messages().find("test.nc:2:1: warning: M128 is not a code of this dialect"), std::string::npos);
}

TEST(Options, ParseAndResolveRefuseOptionsTheyCannotUse) {
  EXPECT_EQ(ParseOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(ResolveOptions{}.invalid(), std::nullopt);
  ParseOptions parse_options;
  parse_options.max_errors = 0;
  EXPECT_EQ(parse_options.invalid(), "max_errors 0 should be >= 1");
  EXPECT_THROW((void)parse("t.nc", "G0 X1\n", parse_options), std::invalid_argument);
  ResolveOptions o;
  o.tool_offset_sign = 0.5;
  EXPECT_EQ(o.invalid(), "tool_offset_sign 0.5 should be 1 or -1");
  o = {};
  o.arc_radius_tolerance_mm = 0;
  EXPECT_EQ(o.invalid(), "arc_radius_tolerance_mm 0 should be > 0");
  o = {};
  o.integer_unit = -0.001;
  EXPECT_EQ(o.invalid(), "integer_unit -0.001 should be > 0");
  o = {};
  o.max_moves = 0;
  EXPECT_EQ(o.invalid(), "max_moves 0 should be >= 1");
  const ParseResult p = parse("t.nc", "G0 X1\n");
  EXPECT_THROW((void)resolve(p.program, o), std::invalid_argument);
}

}  // namespace
}  // namespace ndcomp::nc
