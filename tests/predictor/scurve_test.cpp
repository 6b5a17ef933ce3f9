// S-curve profiles: analytic durations, limits, end conditions, continuity.
#include "ndcomp/predictor/scurve.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ndcomp::pred {
namespace {

const MotionLimits kLimits{250.0, 500.0, 5000.0};  // ab-table linear axes [mm/s, /s^2, /s^3]

TEST(SCurve, LongRestToRestMoveHasTheTextbookDuration) {
  // Cruise reached with full acceleration: T = L/v + v/a + a/j.
  const double length = 200;
  const auto s = SCurve::plan(length, 0, 0, kLimits);
  ASSERT_TRUE(s);
  const MotionLimits& l = kLimits;
  EXPECT_NEAR(s->duration(), length / l.velocity + l.velocity / l.acceleration + l.acceleration / l.jerk, 1e-12);
  EXPECT_NEAR(s->peak_speed(), 250, 1e-12);
  EXPECT_NEAR(s->at(s->duration()).position, length, 1e-9);
}

TEST(SCurve, ShortMoveWithoutCruiseOrConstantAcceleration) {
  // Too short for a_max: the speed-up is two jerk phases, T1 = (L / (2 j))^(1/3) each, the
  // whole move 4 T1 (rest to rest, peak v = j T1^2).
  const double length = 1.0;
  const auto s = SCurve::plan(length, 0, 0, kLimits);
  ASSERT_TRUE(s);
  const double t1 = std::cbrt(length / (2 * kLimits.jerk));
  EXPECT_NEAR(s->duration(), 4 * t1, 1e-9);
  EXPECT_NEAR(s->peak_speed(), kLimits.jerk * t1 * t1, 1e-9);
}

TEST(SCurve, JoinsAtGivenSpeeds) {
  const auto s = SCurve::plan(50, 100, 40, kLimits);
  ASSERT_TRUE(s);
  const MotionState a = s->at(0), b = s->at(s->duration());
  EXPECT_DOUBLE_EQ(a.velocity, 100);
  EXPECT_NEAR(b.velocity, 40, 1e-9);
  EXPECT_NEAR(b.position, 50, 1e-9);
  EXPECT_NEAR(b.acceleration, 0, 1e-9);
}

TEST(SCurve, SpeedAtAPositionIsTheSpeedWhenThere) {
  const auto s = SCurve::plan(50, 100, 40, kLimits);
  ASSERT_TRUE(s);
  for (int i = 0; i <= 10; ++i) {
    const MotionState m = s->at(s->duration() * i / 10);
    EXPECT_NEAR(s->speed_at_position(m.position), m.velocity, 1e-6 * kLimits.velocity) << i;
  }
  EXPECT_NEAR(s->speed_at_position(-1), 100, 1e-9);  // clamped to the ends
  EXPECT_NEAR(s->speed_at_position(60), 40, 1e-9);
}

TEST(SCurve, UnreachableEndSpeedIsReported) {
  // From rest, 1 mm is not enough to reach 200 mm/s.
  EXPECT_FALSE(SCurve::plan(1, 0, 200, kLimits));
  const double v = SCurve::max_end_speed(1, 0, kLimits);
  const auto s = SCurve::plan(1, 0, v, kLimits);
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->at(s->duration()).velocity, v, 1e-9);
  EXPECT_NEAR(s->at(s->duration()).position, 1, 1e-9);
  // Just past it is refused.
  EXPECT_FALSE(SCurve::plan(1, 0, v * 1.001, kLimits));
}

TEST(SCurve, RandomProfilesRespectTheLimitsAndAreContinuous) {
  std::mt19937 rng(20261212);
  std::uniform_real_distribution<double> len(0.001, 300), speed(0, 250);
  for (int n = 0; n < 2000; ++n) {
    // A feasible pair, as the look-ahead makes them: v1 reachable from v0 speeding up, v0
    // reachable from v1 by time reversal when slowing down.
    const double length = len(rng);
    double v0 = speed(rng), v1 = speed(rng);
    v0 = std::min(v0, SCurve::max_end_speed(length, v1, kLimits));
    v1 = std::min(v1, SCurve::max_end_speed(length, v0, kLimits));
    const auto s = SCurve::plan(length, v0, v1, kLimits);
    ASSERT_TRUE(s) << length << " " << v0 << " " << v1;
    SCOPED_TRACE(fmt::format("L {} v0 {} v1 {}", length, v0, v1));
    const double dt = s->duration() / 997;
    MotionState prev = s->at(0);
    for (int k = 1; k <= 997; ++k) {
      const MotionState m = s->at(k * dt);
      ASSERT_LE(m.velocity, kLimits.velocity * (1 + 1e-9));
      ASSERT_GE(m.velocity, -1e-9);
      ASSERT_LE(std::fabs(m.acceleration), kLimits.acceleration * (1 + 1e-9));
      ASSERT_LE(std::fabs(m.acceleration - prev.acceleration) / dt, kLimits.jerk * (1 + 1e-6));
      ASSERT_GE(m.position, prev.position - 1e-12);  // never backwards
      prev = m;
    }
    ASSERT_NEAR(prev.position, length, 1e-9 * std::max(1.0, length));
    ASSERT_NEAR(prev.velocity, v1, 1e-7);
  }
}

TEST(SCurve, SpeedChangeClosedForms) {
  // Full acceleration: ramps a/j, hold dv/a - a/j.
  SCurve::Change c = SCurve::change(0, 200, kLimits);
  EXPECT_DOUBLE_EQ(c.ramp_s, 0.1);
  EXPECT_DOUBLE_EQ(c.hold_s, 0.3);
  // Small change: ramps sqrt(dv/j), no hold.
  c = SCurve::change(10, 30, kLimits);
  EXPECT_DOUBLE_EQ(c.ramp_s, std::sqrt(20.0 / 5000));
  EXPECT_DOUBLE_EQ(c.hold_s, 0);
}

}  // namespace
}  // namespace ndcomp::pred
