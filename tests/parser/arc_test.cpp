// Arcs: G02/G03 in G17/G18/G19, I J K and R forms, full circles, helices, radius checks.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <variant>

#include "arcs.hpp"
#include "ndcomp/parser/geometry.hpp"
#include "test_support.hpp"

namespace ndcomp::nc {
namespace {

constexpr double kTol = 1e-9;
constexpr double kPi = std::numbers::pi;

struct ArcCase {
  const char* name;
  const char* program;
  std::array<double, 3> center;
  double sweep_rad;
  double length_mm;
};

class ArcTest : public ::testing::TestWithParam<ArcCase> {};

TEST_P(ArcTest, CentreSweepAndLength) {
  const ArcCase& c = GetParam();
  const test::Resolved r = test::run(c.program);
  ASSERT_TRUE(r.ok()) << r.messages();
  const std::size_t last = r.tp().moves.size() - 1;
  const Move& m = r.tp().moves[last];
  ASSERT_TRUE(m.kind == MoveKind::kArcCw || m.kind == MoveKind::kArcCcw);
  const Arc& a = r.tp().arcs[m.arc];
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.center[k], c.center[k], kTol) << "XYZ"[k];
  EXPECT_NEAR(arc_sweep_rad(r.tp(), last), c.sweep_rad, 1e-12);
  EXPECT_NEAR(move_length_mm(r.tp(), last), c.length_mm, 1e-9);
}

// Quarter circles of radius 10 from (10,0) about the origin, in every plane and direction,
// hand-computed: centre, sweep pi/2 (or 3pi/2 the long way), length r * sweep.
INSTANTIATE_TEST_SUITE_P(
    Planes, ArcTest,
    ::testing::Values(
        ArcCase{"xy_ccw_ijk", "G0 X10 Y0\nG17 G3 X0 Y10 I-10 J0 F100\n", {0, 0, 0}, kPi / 2, 5 * kPi},
        ArcCase{"xy_cw_ijk", "G0 X10 Y0\nG17 G2 X0 Y10 I-10 F100\n", {0, 0, 0}, 3 * kPi / 2, 15 * kPi},
        ArcCase{"xy_ccw_r", "G0 X10 Y0\nG3 X0 Y10 R10 F100\n", {0, 0, 0}, kPi / 2, 5 * kPi},
        ArcCase{"xy_ccw_negative_r", "G0 X10 Y0\nG3 X0 Y10 R-10 F100\n", {10, 10, 0}, 3 * kPi / 2, 15 * kPi},
        ArcCase{"xy_cw_r", "G0 X10 Y0\nG2 X0 Y10 R10 F100\n", {10, 10, 0}, kPi / 2, 5 * kPi},
        // G18: the arc turns from Z to X; G3 from (Z0,X10) to (Z10,X0) about the origin.
        ArcCase{"zx_ccw_ijk", "G0 X10 Z0\nG18 G3 X0 Z10 I-10 K0 F100\n", {0, 0, 0}, 3 * kPi / 2, 15 * kPi},
        ArcCase{"zx_cw_ijk", "G0 X10 Z0\nG18 G2 X0 Z10 I-10 F100\n", {0, 0, 0}, kPi / 2, 5 * kPi},
        ArcCase{"zx_cw_r", "G0 X10 Z0\nG18 G2 X0 Z10 R10 F100\n", {0, 0, 0}, kPi / 2, 5 * kPi},
        ArcCase{"yz_ccw_ijk", "G0 Y10 Z0\nG19 G3 Y0 Z10 J-10 F100\n", {0, 0, 0}, kPi / 2, 5 * kPi},
        ArcCase{"yz_cw_ijk", "G0 Y10 Z0\nG19 G2 Y0 Z10 J-10 F100\n", {0, 0, 0}, 3 * kPi / 2, 15 * kPi},
        ArcCase{"yz_ccw_r", "G0 Y10 Z0\nG19 G3 Y0 Z10 R10 F100\n", {0, 0, 0}, kPi / 2, 5 * kPi},
        ArcCase{"full_circle", "G0 X10 Y0\nG3 X10 Y0 I-10 F100\n", {0, 0, 0}, 2 * kPi, 20 * kPi},
        ArcCase{"two_turns", "G0 X10 Y0\nG3 X10 Y0 I-10 P2 F100\n", {0, 0, 0}, 4 * kPi, 40 * kPi},
        // Helix: a full turn rising 5 mm.
        ArcCase{"helix", "G0 X10 Y0 Z0\nG3 X10 Y0 Z5 I-10 F100\n", {0, 0, 0}, 2 * kPi, std::hypot(20 * kPi, 5.0)},
        ArcCase{"absolute_ijk", "G90.1 G0 X12 Y2\nG3 X2 Y12 I2 J2 F100\n", {2, 2, 0}, kPi / 2, 5 * kPi}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(Arc, HelixMovesTheNormalAxisLinearly) {
  const test::Resolved r = test::run("G0 X10 Y0 Z0\nG3 X-10 Y0 Z5 A30 I-10 F100\n");
  ASSERT_TRUE(r.ok()) << r.messages();
  EXPECT_NEAR(r.tp().moves[1].end[kZ], 5, kTol);
  EXPECT_NEAR(r.tp().arcs[0].center[kZ], 0, kTol);  // the normal coordinate is the start's
}

TEST(Arc, EndRadiusCheckQuotesBothRadiiAndTheTolerance) {
  const test::Resolved r = test::run("G0 X10 Y0\nG3 X0 Y10.5 I-10 F100\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.messages(),
            "test.nc:2:1: error: G03 end radius 10.5000 mm differs from start "
            "10.0000 mm (tol 0.0283 mm)\n");
}

TEST(Arc, RadiusToleranceBoundaryAsLinuxCnc) {
  // 2 sqrt(2) x 0.01 mm absolute or 0.1 % relative, whichever is larger.
  EXPECT_TRUE(test::run("G0 X10\nG3 X0 Y10.028 I-10 F100\n").ok());
  EXPECT_FALSE(test::run("G0 X10\nG3 X0 Y10.029 I-10 F100\n").ok());
  EXPECT_TRUE(test::run("G0 X1000\nG3 X0 Y1000.9 I-1000 F100\n").ok());
  EXPECT_FALSE(test::run("G0 X1000\nG3 X0 Y1001.1 I-1000 F100\n").ok());
}

TEST(Arc, RTooSmallForTheChord) {
  const test::Resolved r = test::run("G0 X0 Y0\nG2 X30 Y0 R10 F100\n");
  EXPECT_EQ(r.messages(), "test.nc:2:11: error: R10.0000 mm is less than half the chord 15.0000 mm\n");
}

TEST(Arc, RFullCircleIsRefused) {
  const test::Resolved r = test::run("G0 X10\nG2 X10 R5 F100\n");
  EXPECT_NE(r.messages().find("a full circle needs I J K"), std::string::npos);
}

TEST(Arc, CentreOffsetOutsideThePlaneIsRefused) {
  const test::Resolved r = test::run("G0 X10\nG17 G2 X0 Y10 I-10 K1 F100\n");
  EXPECT_NE(r.messages().find("K is not a centre offset in the G17 XY plane"), std::string::npos);
}

// arc_of alone: the geometry of the words, values worked out by hand.
detail::ArcWords xy_words(AxisVector start, AxisVector end) {
  detail::ArcWords w;
  w.start = start;
  w.end = end;
  w.tolerance_mm = 0.002;
  w.tolerance_rel = 1e-3;
  return w;
}

Arc made(const detail::ArcWords& w) {
  const auto a = detail::arc_of(w);
  EXPECT_TRUE(std::holds_alternative<Arc>(a)) << std::get<detail::ArcRefusal>(a).message;
  return std::holds_alternative<Arc>(a) ? std::get<Arc>(a) : Arc{};
}

TEST(ArcOf, RGivesTheCentreOnTheSideOfItsSignAndDirection) {
  // From (0, 0) to (8, 0) with |R| 5: half chord 4, the centre 3 off the chord.
  detail::ArcWords w = xy_words({0, 0, 2}, {8, 0, 7});
  w.radius = 5;
  w.clockwise = true;  // G2, the short way: over the top, the centre below
  Arc a = made(w);
  EXPECT_NEAR(a.center[0], 4, kTol);
  EXPECT_NEAR(a.center[1], -3, kTol);
  EXPECT_NEAR(a.center[2], 2, kTol);  // the normal coordinate: the start's
  EXPECT_NEAR(a.start_radius_mm, 5, kTol);
  EXPECT_NEAR(a.end_radius_mm, 5, kTol);
  w.radius = -5;  // the long way round: the centre above
  EXPECT_NEAR(made(w).center[1], 3, kTol);
  w.clockwise = false;  // G3 the long way: below again
  EXPECT_NEAR(made(w).center[1], -3, kTol);
}

TEST(ArcOf, CentreWordsAreOffsetsOrUnderG901TheCentre) {
  detail::ArcWords w = xy_words({1, 1, 0}, {7, 1, 0});
  w.offset1 = 3;
  w.offset2 = -4;
  Arc a = made(w);
  EXPECT_NEAR(a.center[0], 4, kTol);
  EXPECT_NEAR(a.center[1], -3, kTol);
  w.absolute_centre = true;
  w.offset1 = 4;
  w.offset2 = -3;
  a = made(w);
  EXPECT_NEAR(a.center[0], 4, kTol);
  EXPECT_NEAR(a.center[1], -3, kTol);
  // G18: the plane's axes are Z then X (offsets K I); Y, normal to it, stays the start's.
  w = xy_words({0, 5, 0}, {0, 5, 8});
  w.plane = Plane::kZX;
  w.offset1 = 4;   // K
  w.offset2 = -3;  // I
  a = made(w);
  EXPECT_NEAR(a.center[2], 4, kTol);
  EXPECT_NEAR(a.center[0], -3, kTol);
  EXPECT_NEAR(a.center[1], 5, kTol);
}

TEST(ArcOf, SaysWhyTheWordsMakeNoArcAndWhomToBlame) {
  auto refusal = [](const detail::ArcWords& w) {
    const auto a = detail::arc_of(w);
    return std::holds_alternative<detail::ArcRefusal>(a) ? std::get<detail::ArcRefusal>(a)
                                                         : detail::ArcRefusal{false, "an arc"};
  };
  detail::ArcWords w = xy_words({0, 0, 0}, {8, 0, 0});
  w.radius = 3.9;
  EXPECT_TRUE(refusal(w).at_r);
  EXPECT_EQ(refusal(w).message, "R3.9000 mm is less than half the chord 4.0000 mm");
  w.radius = 3.997;  // within 0.002 mm + 1e-3 of R: taken as a half circle
  EXPECT_EQ(refusal(w).message, "an arc");
  w.radius = 2e6;
  EXPECT_EQ(refusal(w).message, "R2e+06 mm is larger than any machine's arc (at most 1e+06 mm); program a line");
  w = xy_words({1, 1, 0}, {1, 1, 0});
  w.radius = 5;
  EXPECT_EQ(refusal(w).message, "R arc with end point equal to start: a full circle needs I J K");
  w = xy_words({0, 0, 0}, {9, 0, 0});
  w.offset1 = 4;
  w.offset2 = -2;  // start radius sqrt(20) = 4.4721, end sqrt(29) = 5.3852
  EXPECT_FALSE(refusal(w).at_r);
  EXPECT_EQ(refusal(w).message, "G03 end radius 5.3852 mm differs from start 4.4721 mm (tol 0.0054 mm)");
  w = xy_words({0, 0, 0}, {9, 0, 0});
  EXPECT_EQ(refusal(w).message, "arc with zero radius");
}

}  // namespace
}  // namespace ndcomp::nc
