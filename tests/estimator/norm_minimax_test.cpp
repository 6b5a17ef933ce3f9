// The minimax of norms against cases with a known answer and against sampled points, with its
// dual bound never above the optimum.
#include "ndcomp/estimator/norm_minimax.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ndcomp::est {
namespace {

/// |p_j - y| for points p_j (a_j = p_j, B_j = -I): the smallest ball around the points.
std::vector<NormTerm> ball_around(const std::vector<Eigen::Vector3d>& points) {
  std::vector<NormTerm> terms;
  for (const Eigen::Vector3d& p : points) {
    NormTerm t;
    t.a = p;
    t.b = -TermMatrix::Identity(3, 3);
    terms.push_back(t);
  }
  return terms;
}

double largest(const std::vector<NormTerm>& terms, const SmallVector& y) {
  double v = 0;
  for (const NormTerm& t : terms) v = std::max(v, (t.a + t.b * y).norm());
  return v;
}

TEST(NormMinimax, SmallestBallOfATetrahedronIsItsCircumsphere) {
  // A regular tetrahedron of edge 2 sqrt(2), moved off the origin: centre (1, 2, 3), radius sqrt(3).
  const Eigen::Vector3d c(1, 2, 3);
  const NormMinimax r =
      minimize_max_norm(ball_around({c + Eigen::Vector3d(1, 1, 1), c + Eigen::Vector3d(1, -1, -1),
                                     c + Eigen::Vector3d(-1, 1, -1), c + Eigen::Vector3d(-1, -1, 1)}));
  EXPECT_NEAR((r.y - c).norm(), 0, 1e-9);
  EXPECT_NEAR(r.value, std::sqrt(3.0), 1e-12);
  EXPECT_LE(r.lower_bound, std::sqrt(3.0) + 1e-15);
  EXPECT_LE(r.gap(), 1e-11);
}

TEST(NormMinimax, AnInnerPointDoesNotMoveTheBallOfTwo) {
  // Two points 4 apart and one between them: the ball is the pair's, radius 2.
  const NormMinimax r =
      minimize_max_norm(ball_around({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(4, 0, 0), Eigen::Vector3d(1, 0.5, 0)}),
                        NormMinimaxOptions{.radius = 100});
  EXPECT_NEAR((r.y - Eigen::Vector3d(2, 0, 0)).norm(), 0, 1e-9);
  EXPECT_NEAR(r.value, 2, 1e-12);
  EXPECT_LE(r.gap(), 1e-11);
  // The two ends are the active terms, with equal multipliers.
  ASSERT_EQ(r.active.size(), 2U);
  EXPECT_NEAR(r.multipliers[0], 0.5, 1e-9);
}

TEST(NormMinimax, NoSampledPointBeatsTheSolutionAndTheBoundHolds) {
  // Residuals in planes (rank-2 terms, as the registration's), six unknowns; the optimum found
  // is compared with 20,000 random points near it and with the bound.
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0, 1);
  for (int trial = 0; trial < 8; ++trial) {
    std::vector<NormTerm> terms(static_cast<std::size_t>(5 + 3 * trial));
    for (NormTerm& t : terms) {
      t.a = 0.05 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      t.b = TermMatrix::Zero(3, 6);
      for (Eigen::Index i = 0; i < 3; ++i) {
        for (Eigen::Index j = 0; j < 6; ++j) t.b(i, j) = normal(rng);
      }
      const Eigen::Vector3d u = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      t.a -= u * u.dot(t.a);
      t.b -= u * (u.transpose() * t.b);
    }
    const NormMinimax r = minimize_max_norm(terms, NormMinimaxOptions{.radius = 10});
    EXPECT_LE(r.gap(), 1e-11) << trial;
    EXPECT_LE(r.lower_bound, r.value + 1e-15) << trial;
    double best_sampled = std::numeric_limits<double>::infinity();
    std::uniform_real_distribution<double> offset(-1e-3, 1e-3);
    for (int k = 0; k < 20000; ++k) {
      SmallVector y = r.y;
      for (Eigen::Index i = 0; i < 6; ++i) y[i] += offset(rng);
      double v = 0;
      for (const NormTerm& t : terms) v = std::max(v, (t.a + t.b * y).norm());
      best_sampled = std::min(best_sampled, v);
    }
    EXPECT_GE(best_sampled, r.lower_bound) << trial;
    EXPECT_GE(best_sampled, r.value - 1e-12) << trial;
  }
}

TEST(NormMinimax, ADirectionNoTermSeesStaysAtZero) {
  // y has 4 components, the terms depend on the first 3 only: the 4th is held, bounded or not.
  std::vector<NormTerm> terms = ball_around({Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 0, 0)});
  for (NormTerm& t : terms) {
    t.b.conservativeResize(3, 4);
    t.b.col(3).setZero();
  }
  for (const double radius : {1.0, std::numeric_limits<double>::infinity()}) {
    const NormMinimax r = minimize_max_norm(terms, NormMinimaxOptions{.radius = radius});
    EXPECT_NEAR(r.value, 1, 1e-12) << radius;
    EXPECT_NEAR(r.y[3], 0, 1e-12) << radius;
    EXPECT_LE(r.gap(), 1e-11) << radius;
  }
}

TEST(NormMinimax, NoDirectionAnyTermSeesLeavesYAtZero) {
  // Every B is 0: nothing can change the largest norm, |(0, 3, 4)| = 5.
  std::vector<NormTerm> terms = ball_around({Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 3, 4)});
  for (NormTerm& t : terms) t.b.setZero();
  const NormMinimax r = minimize_max_norm(terms);
  ASSERT_EQ(r.y.size(), 3);
  EXPECT_EQ(r.y.norm(), 0);
  EXPECT_NEAR(r.value, 5, 1e-15);
  EXPECT_NEAR(r.lower_bound, 5, 1e-15);
}

TEST(NormMinimax, AMixedDirectionNoTermSeesStaysAtZero) {
  // The 4th column repeats the 1st: y_1 + y_4 matters, y_1 - y_4 does not. Unbounded, the
  // problem has a line of optima; the one taken does not move along it. Points (3, 0, 0) and
  // (1, 0, 0): the ball's centre at y_1 + y_4 = 2.
  std::vector<NormTerm> terms = ball_around({Eigen::Vector3d(3, 0, 0), Eigen::Vector3d(1, 0, 0)});
  for (NormTerm& t : terms) {
    t.b.conservativeResize(3, 4);
    t.b.col(3) = t.b.col(0);
  }
  const NormMinimax r = minimize_max_norm(terms);
  EXPECT_NEAR(r.value, 1, 1e-12);
  EXPECT_NEAR(r.y[0] + r.y[3], 2, 1e-9);
  EXPECT_NEAR(r.y[0] - r.y[3], 0, 1e-9);  // the least y on the line of optima
  EXPECT_LE(r.gap(), 1e-11);
}

TEST(NormMinimax, SaysHowItEnded) {
  const std::vector<NormTerm> ball =
      ball_around({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(4, 0, 0), Eigen::Vector3d(1, 0.5, 0)});
  const NormMinimax cold = minimize_max_norm(ball);
  EXPECT_LE(cold.gap(), 1e-11);
  EXPECT_NE(cold.termination, NormMinimaxTermination::kOpenGap);
  // The same problem about its solution (a warm start's premise: the optimum near y = 0), warm
  // from it: the active terms alone end it, without a barrier step.
  const NormMinimax warm = minimize_max_norm(
      ball_around({Eigen::Vector3d(-2, 0, 0), Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(-1, 0.5, 0)}), {}, &cold);
  EXPECT_EQ(warm.termination, NormMinimaxTermination::kActiveSet);
  EXPECT_EQ(warm.newton_steps, 0);
  EXPECT_NEAR(warm.value, 2, 1e-12);
  // Two Newton steps cannot close the gap: said so, and the bound still holds.
  const NormMinimax cut = minimize_max_norm(ball, NormMinimaxOptions{.polish_gap = 0, .max_newton_steps = 2});
  EXPECT_EQ(cut.termination, NormMinimaxTermination::kOpenGap);
  EXPECT_GT(cut.gap(), 1e-11);
  EXPECT_LE(cut.lower_bound, 2 + 1e-15);
}

TEST(ActiveSet, FromNearTheCentreOfATetrahedronItReachesTheCircumcentre) {
  const Eigen::Vector3d c(1, 2, 3);
  const std::vector<NormTerm> terms = ball_around({c + Eigen::Vector3d(1, 1, 1), c + Eigen::Vector3d(1, -1, -1),
                                                   c + Eigen::Vector3d(-1, 1, -1), c + Eigen::Vector3d(-1, -1, 1)});
  // A local method: from a point near the centre, the largest norm there as its bound.
  NormMinimax out;
  out.y = c + Eigen::Vector3d(0.3, -0.2, 0.1);
  out.value = largest(terms, out.y);
  ASSERT_TRUE(solve_on_active_set(terms, {0, 1, 2, 3}, {1, 1, 1, 1}, 100, out));
  EXPECT_NEAR((out.y - c).norm(), 0, 1e-12);
  EXPECT_NEAR(out.value, std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(out.lower_bound, std::sqrt(3.0), 1e-12);
  ASSERT_EQ(out.multipliers.size(), 4U);
  for (const double m : out.multipliers) EXPECT_NEAR(m, 0.25, 1e-12);  // by symmetry
}

TEST(ActiveSet, LetsGoOfATermBelowTheMaximumAndTakesInOneAboveIt) {
  // Points 0 and 4 on x and a third at (2, h): for h < 2 the ball of the two ends holds it
  // (centre (2, 0), radius 2); for h > 2 all three are on the ball, centre (2, (h^2 - 4) / 2h).
  auto ball_with = [](double h) {
    return ball_around({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(4, 0, 0), Eigen::Vector3d(2, h, 0)});
  };
  auto near_the_optimum = [](const std::vector<NormTerm>& terms) {
    NormMinimax start;
    start.y = Eigen::Vector3d(1.9, 0.05, 0);
    start.value = largest(terms, start.y);
    return start;
  };
  // h = 1.9 with all three held: the third's multiplier turns negative, it is let go.
  const std::vector<NormTerm> inside = ball_with(1.9);
  NormMinimax dropped = near_the_optimum(inside);
  ASSERT_TRUE(solve_on_active_set(inside, {0, 1, 2}, {0.4, 0.4, 0.2}, 100, dropped));
  EXPECT_NEAR((dropped.y - Eigen::Vector3d(2, 0, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(dropped.lower_bound, 2, 1e-12);
  EXPECT_EQ(dropped.active, (std::vector<std::size_t>{0, 1}));
  // h = 2.1 with the two ends held: the third rises above them and is taken in.
  const std::vector<NormTerm> above = ball_with(2.1);
  NormMinimax taken = near_the_optimum(above);
  ASSERT_TRUE(solve_on_active_set(above, {0, 1}, {0.5, 0.5}, 100, taken));
  const double y = (2.1 * 2.1 - 4) / (2 * 2.1);
  EXPECT_NEAR((taken.y - Eigen::Vector3d(2, y, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(taken.value, std::sqrt(4 + y * y), 1e-12);
  EXPECT_EQ(taken.active.size(), 3U);
}

TEST(ActiveSet, FailsWithoutTouchingTheResultWhereItCannotEndInAnOptimum) {
  const std::vector<NormTerm> terms =
      ball_around({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(4, 0, 0), Eigen::Vector3d(1, 0.5, 0)});
  NormMinimax start;
  start.y = Eigen::Vector3d(1.9, 0.05, 0);
  start.value = largest(terms, start.y);
  // The optimum (2, 0, 0) lies outside a radius of 1.95.
  NormMinimax bounded = start;
  EXPECT_FALSE(solve_on_active_set(terms, {0, 1}, {0.5, 0.5}, 1.95, bounded));
  EXPECT_EQ(bounded.y, start.y);
  EXPECT_EQ(bounded.value, start.value);
  // A local method: one term held alone has no stationary point (its gradient never vanishes),
  // and the method does not search for the set (the barrier of minimize_max_norm does).
  NormMinimax alone = start;
  EXPECT_FALSE(solve_on_active_set(terms, {0}, {1}, 100, alone));
  EXPECT_EQ(alone.y, start.y);
  EXPECT_TRUE(alone.active.empty());
}

}  // namespace
}  // namespace ndcomp::est
