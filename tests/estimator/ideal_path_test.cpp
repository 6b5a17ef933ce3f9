// The ideal path: spline accuracy against analytic curves, exact foot points, corners.
#include "ndcomp/estimator/ideal_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace ndcomp::est {
namespace {

constexpr double kPi = std::numbers::pi;

/// Points of an arc of radius r (z = 0) from 0 to `sweep`, `n` of them.
std::vector<Vec3> arc(double r, double sweep, int n) {
  std::vector<Vec3> p;
  for (int i = 0; i < n; ++i) {
    const double a = sweep * i / (n - 1);
    p.emplace_back(r * std::cos(a), r * std::sin(a), 0);
  }
  return p;
}

TEST(IdealPath, SplineThroughArcPointsFollowsTheArc) {
  // 1 um chord sampling of a 20 mm radius: 0.4 mm spacing, as the test pieces are made.
  const double r = 20, step = std::sqrt(8 * r * 1e-3);
  const int n = static_cast<int>(1.5 * kPi * r / step) + 1;
  const IdealPath path(arc(r, 1.5 * kPi, n), {});
  ASSERT_EQ(path.pieces(), 1u);
  double worst_inner = 0, worst_end = 0;
  for (int i = 0; i <= 10000; ++i) {
    const double u = path.length(0) * i / 10000;
    const double off = std::fabs(path.point(0, u).norm() - r);
    (u > 5 && u < path.length(0) - 5 ? worst_inner : worst_end) =
        std::max(u > 5 && u < path.length(0) - 5 ? worst_inner : worst_end, off);
  }
  EXPECT_LT(worst_inner, 2e-8);  // far below the 1 um of the polyline
  EXPECT_LT(worst_end, 2e-7);    // the end spans (not-a-knot): 0.09 um at 0.4 mm spacing
}

TEST(IdealPath, FootPointsOfOffsetPointsAreExact) {
  const double r = 20;
  const IdealPath path(arc(r, 1.5 * kPi, 400), {});
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> angle(0.3, 1.5 * kPi - 0.3), offset(-0.5, 0.5);
  for (int i = 0; i < 200; ++i) {
    const double a = angle(rng), dr = offset(rng), dz = offset(rng);
    const Vec3 p((r + dr) * std::cos(a), (r + dr) * std::sin(a), dz);
    const Foot f = path.foot(p);
    EXPECT_NEAR(f.distance, std::hypot(dr, dz), 1e-7) << i;
    EXPECT_NEAR(std::atan2(f.point.y(), f.point.x()), std::remainder(a, 2 * kPi), 1e-7) << i;
    // The foot is a foot: the offset is normal to the tangent there.
    EXPECT_NEAR(path.tangent(f.piece, f.u).normalized().dot((p - f.point).normalized()), 0, 1e-6);
    // Starting near the foot gives the same foot.
    Foot near = f;
    near.u = std::max(0.0, f.u - 0.3);
    EXPECT_NEAR(path.foot_near(p, near).distance, f.distance, 1e-12);
  }
}

TEST(IdealPath, CornersSplitThePathAndFeetCanFallOnThem) {
  // An L: 10 mm along x, then 10 mm along y; points every 0.5 mm.
  std::vector<Vec3> p;
  for (int i = 0; i <= 20; ++i) p.emplace_back(0.5 * i, 0, 0);
  for (int i = 1; i <= 20; ++i) p.emplace_back(10, 0.5 * i, 0);
  const IdealPath path(p, {});
  ASSERT_EQ(path.pieces(), 2u);
  EXPECT_NEAR(path.length(0), 10, 1e-12);
  // Straight pieces stay straight (no overshoot of a spline across the corner).
  for (int i = 0; i <= 100; ++i) EXPECT_NEAR(path.point(0, 0.1 * i).y(), 0, 1e-12);
  // Outside the corner the nearest point is the corner itself (the paper's Fig. 11 vertex case).
  const Foot f = path.foot(Vec3(11, -1, 0));
  EXPECT_NEAR(f.distance, std::sqrt(2.0), 1e-9);
  EXPECT_NEAR((f.point - Vec3(10, 0, 0)).norm(), 0, 1e-9);
  // Inside, the nearer leg.
  EXPECT_NEAR(path.foot(Vec3(9, 3, 0)).distance, 1, 1e-9);
  EXPECT_NEAR(path.foot(Vec3(7, 1, 0)).distance, 1, 1e-9);
}

TEST(IdealPath, VerticesAndRunsOfAClosedContourWithABreak) {
  // A closed square (10 mm sides, points every 2.5 mm, its end on its start), a repeated
  // point, then a break and a separate line.
  std::vector<Vec3> p;
  const Vec3 corner[] = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0}, {0, 0, 0}};
  for (int side = 0; side < 4; ++side) {
    for (int i = side == 0 ? 0 : 1; i <= 4; ++i) p.push_back(corner[side] + (corner[side + 1] - corner[side]) * i / 4.0);
  }
  p.push_back(p.back());  // index 17 repeats 16
  const std::size_t line = p.size();
  for (int i = 0; i <= 4; ++i) p.emplace_back(20, i, 0);
  const IdealPath path(p, {}, {}, {line});
  ASSERT_EQ(path.pieces(), 5u);  // four sides, the line
  ASSERT_EQ(path.runs(), 2u);
  EXPECT_NEAR(path.run_length(0), 40, 1e-12);
  EXPECT_NEAR(path.run_length(1), 4, 1e-12);
  // The start and the end are one point; their vertices are 40 mm apart along the run, where
  // the nearest-point search can only give one of them.
  EXPECT_NEAR(path.position(path.vertex(0)).s, 0, 1e-12);
  EXPECT_NEAR(path.position(path.vertex(16)).s, 40, 1e-12);
  EXPECT_NEAR(path.position(path.vertex(17)).s, 40, 1e-12);
  // Along the run every point sits at its distance from the start, corners included.
  for (std::size_t i = 0; i <= 16; ++i) {
    const Foot v = path.vertex(i);
    EXPECT_NEAR((v.point - p[i]).norm(), 0, 1e-12) << i;
    EXPECT_NEAR(path.position(v).s, 2.5 * static_cast<double>(i), 1e-12) << i;
    EXPECT_EQ(path.position(v).run, 0u);
  }
  EXPECT_EQ(path.position(path.vertex(4)).run, 0u);
  EXPECT_EQ(path.vertex(4).piece, 1u);  // a corner: the piece it starts
  EXPECT_EQ(path.position(path.vertex(line)).run, 1u);
  EXPECT_NEAR(path.position(path.vertex(line + 3)).s, 3, 1e-12);
}

TEST(IdealPath, HelixAndToolAxis) {
  // A helix r = 10, pitch 5 mm/turn, 2 turns; tool axis tilting along it.
  std::vector<Vec3> p, a;
  for (int i = 0; i <= 600; ++i) {
    const double t = 4 * kPi * i / 600;
    p.emplace_back(10 * std::cos(t), 10 * std::sin(t), 5 * t / (2 * kPi));
    a.push_back(Vec3(std::sin(0.2 * t), 0, std::cos(0.2 * t)));
  }
  const IdealPath path(p, a);
  ASSERT_EQ(path.pieces(), 1u);
  for (int i = 1; i < 20; ++i) {
    const double t = 4 * kPi * i / 20;
    const Vec3 on(10 * std::cos(t), 10 * std::sin(t), 5 * t / (2 * kPi));
    const Vec3 radial(std::cos(t), std::sin(t), 0);
    const Foot f = path.foot(on + 0.2 * radial);
    EXPECT_NEAR(f.distance, 0.2, 1e-6) << i;
    const Vec3 axis = path.axis(f.piece, f.u);
    EXPECT_NEAR(axis.norm(), 1, 1e-12);
    EXPECT_NEAR(std::acos(std::clamp(axis.dot(Vec3(std::sin(0.2 * t), 0, std::cos(0.2 * t))), -1.0, 1.0)), 0, 1e-5);
  }
}

}  // namespace
}  // namespace ndcomp::est
