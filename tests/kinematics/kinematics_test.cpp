// Forward/inverse kinematics of every shipped machine: closed-form oracle, round trips,
// Jacobian, singularity, +-180 deg continuity, limits.
#include "ndcomp/kinematics/kinematics.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

#include "ndcomp/core/units.hpp"

namespace ndcomp::kin {
namespace {

using units::deg_to_rad;

/// Seed and count of the property tests; override with NDCOMP_SEED / NDCOMP_COUNT.
unsigned seed() {
  const char* s = std::getenv("NDCOMP_SEED");
  return s ? static_cast<unsigned>(std::strtoul(s, nullptr, 10)) : 20261212u;
}
int count() {
  const char* s = std::getenv("NDCOMP_COUNT");
  return s ? std::atoi(s) : 10000;
}

Machine builtin(const std::string& name) {
  MachineResult r = load_machine(name);
  EXPECT_TRUE(r.machine) << (r.diagnostics.empty() ? "" : r.diagnostics[0].format());
  return *r.machine;
}

/// A random pose inside the limits (continuous axes over +-400 deg), at least `margin` rad
/// from the limits of limited rotary axes.
JointVector random_pose(const Machine& m, std::mt19937& rng, double margin = 0) {
  JointVector q = JointVector::Zero();
  for (int i = 0; i < kAxisCount; ++i) {
    if (!m.has_axis[i]) continue;
    const AxisLimits& l = m.limits[i];
    const double lo = l.continuous ? deg_to_rad(-400) : l.min + (is_rotary(i) ? margin : 0);
    const double hi = l.continuous ? deg_to_rad(400) : l.max - (is_rotary(i) ? margin : 0);
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

const std::vector<std::string> kMachines{"ab-table", "ac-table", "bc-table", "head-head", "head-table", "xyzac-trt"};

TEST(Kinematics, AbTableAgreesWithThePapersClosedForm) {
  // The closed form (PAPER.md, z-row typo corrected) is only the oracle; the code uses the chain.
  const Machine m = builtin("ab-table");
  const double l = m.tool_length_mm;
  std::mt19937 rng(seed());
  SCOPED_TRACE(fmt::format("seed {}", seed()));
  for (int n = 0; n < count(); ++n) {
    const JointVector q = random_pose(m, rng);
    const double x = q[kX], y = q[kY], z = q[kZ], a = q[kA], b = q[kB];
    const Eigen::Vector3d tip(x * std::cos(b) + (l + z) * std::cos(a) * std::sin(b) + y * std::sin(a) * std::sin(b),
                              y * std::cos(a) - (l + z) * std::sin(a),
                              x * std::sin(b) - y * std::sin(a) * std::cos(b) - (l + z) * std::cos(a) * std::cos(b));
    const Eigen::Vector3d axis(-std::cos(a) * std::sin(b), std::sin(a), std::cos(a) * std::cos(b));
    const ToolPose p = forward(m, q);
    ASSERT_LT((p.tip - tip).norm(), 1e-9) << q.transpose();
    ASSERT_LT((p.axis - axis).norm(), 1e-12) << q.transpose();
  }
}

TEST(Kinematics, XyzacTrtAgreesWithLinuxcncsTrtKinematics) {
  // LinuxCNC's xyzac-trt-kins forward map (trtfuncs, rot-points 0), written out here as the
  // oracle: its pivot offsets dy, dz and the tool offset dt, which it adds to dz because its Z
  // joint carries the tool length; the work position it returns still includes dt in z.
  const Machine m = builtin("xyzac-trt");
  const double dy = 20, dz0 = 10;
  std::mt19937 rng(seed() + 3);
  SCOPED_TRACE(fmt::format("seed {}", seed() + 3));
  for (int n = 0; n < count(); ++n) {
    const JointVector q = random_pose(m, rng);
    const double dt = std::uniform_real_distribution<double>(0, 60)(rng);
    const double dz = dz0 + dt;
    const double x = q[kX], y = q[kY], z = q[kZ], a = q[kA], c = q[kC];
    const Eigen::Vector3d pos(std::cos(c) * x + std::sin(c) * std::cos(a) * (y - dy) +
                                  std::sin(c) * std::sin(a) * (z - dz) + std::sin(c) * dy,
                              -std::sin(c) * x + std::cos(c) * std::cos(a) * (y - dy) +
                                  std::cos(c) * std::sin(a) * (z - dz) + std::cos(c) * dy,
                              -std::sin(a) * (y - dy) + std::cos(a) * (z - dz) + dz);
    const Eigen::Vector3d tip = pos - Eigen::Vector3d(0, 0, dt);
    const Eigen::Vector3d axis(std::sin(c) * std::sin(a), std::cos(c) * std::sin(a), std::cos(a));
    const ToolPose p = forward(m, q, dt);
    ASSERT_LT((p.tip - tip).norm(), 1e-9) << q.transpose() << " tool " << dt;
    ASSERT_LT((p.axis - axis).norm(), 1e-12) << q.transpose();
  }
}

class EveryMachine : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryMachine, InverseOfForwardIsTheSamePose) {
  const Machine m = builtin(GetParam());
  std::mt19937 rng(seed());
  SCOPED_TRACE(fmt::format("seed {}", seed()));
  int checked = 0;
  for (int n = 0; n < count(); ++n) {
    const JointVector q = random_pose(m, rng, deg_to_rad(1));
    const ToolPose p = forward(m, q);
    // Away from the singularity (tool axis along the first rotary axis' turn).
    const auto j = jacobian(m, q);
    if (j.bottomRows<3>().col(m.rotary_axes[0]).norm() < 1e-3 ||
        j.bottomRows<3>().col(m.rotary_axes[1]).norm() < 1e-3) {
      continue;
    }
    JointVector previous = q;
    for (int r : m.rotary_axes) previous[r] += deg_to_rad(0.5);  // a neighbouring pose
    const auto s = inverse(m, p, previous);
    ASSERT_TRUE(s) << s.error() << " at " << q.transpose();
    ASSERT_LT((s->q.head<3>() - q.head<3>()).norm(), 1e-9) << q.transpose() << " -> " << s->q.transpose();
    for (int r : m.rotary_axes) ASSERT_NEAR(s->q[r], q[r], 1e-9) << kAxisLetters[r];
    ++checked;
  }
  EXPECT_GT(checked, count() * 9 / 10);
}

TEST_P(EveryMachine, ForwardOfInverseReachesThePose) {
  const Machine m = builtin(GetParam());
  std::mt19937 rng(seed() + 1);
  SCOPED_TRACE(fmt::format("seed {}", seed() + 1));
  for (int n = 0; n < count(); ++n) {
    const ToolPose p = forward(m, random_pose(m, rng));
    InverseOptions o;
    o.check_limits = false;  // any previous pose: the nearest solution may lie past a limit
    const auto s = inverse(m, p, random_pose(m, rng), o);
    ASSERT_TRUE(s) << s.error();
    const ToolPose back = forward(m, s->q);
    ASSERT_LT((back.tip - p.tip).norm(), 1e-9);
    // 1e-11: random poses include ones near the singularity, where the angles lose digits.
    ASSERT_LT((back.axis - p.axis).norm(), 1e-11);
  }
}

TEST_P(EveryMachine, JacobianAgreesWithCentralDifferences) {
  const Machine m = builtin(GetParam());
  std::mt19937 rng(seed() + 2);
  for (int n = 0; n < 200; ++n) {
    const JointVector q = random_pose(m, rng);
    const auto j = jacobian(m, q);
    for (int i = 0; i < kAxisCount; ++i) {
      const double h = is_rotary(i) ? 1e-6 : 1e-4;
      JointVector qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const ToolPose a = forward(m, qp), b = forward(m, qm);
      Eigen::Matrix<double, 6, 1> d;
      d << (a.tip - b.tip) / (2 * h), (a.axis - b.axis) / (2 * h);
      ASSERT_LT((j.col(i) - d).norm(), 1e-6) << GetParam() << " column " << kAxisLetters[i];
    }
  }
}

TEST_P(EveryMachine, WithTipReachesTheTipAndKeepsTheRotaryAxes) {
  const Machine m = builtin(GetParam());
  std::mt19937 rng(seed() + 4);
  std::uniform_real_distribution<double> offset(-50, 50), length(0, 200);
  for (int n = 0; n < count(); ++n) {
    const JointVector q = random_pose(m, rng);
    const double tool = length(rng);
    const Eigen::Vector3d tip = forward(m, q, tool).tip + Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    const JointVector r = with_tip(m, q, tip, tool);
    ASSERT_LT((forward(m, r, tool).tip - tip).norm(), 1e-9) << q.transpose();
    ASSERT_EQ(r.tail<3>(), q.tail<3>());
  }
}

INSTANTIATE_TEST_SUITE_P(Shipped, EveryMachine, ::testing::ValuesIn(kMachines), [](const auto& param_info) {
  std::string s = param_info.param;
  std::replace(s.begin(), s.end(), '-', '_');
  return s;
});

TEST(Kinematics, AbTableSingularityKeepsBWhereItWas) {
  // A = 90 deg: the tool axis lies along y, which B turns about: B is undetermined.
  const Machine m = builtin("ab-table");
  JointVector q = JointVector::Zero();
  q << 10, 20, 5, deg_to_rad(90), deg_to_rad(30), 0;
  const ToolPose p = forward(m, q);
  JointVector previous = q;
  previous[kB] = deg_to_rad(-47);
  const auto s = inverse(m, p, previous);
  ASSERT_TRUE(s) << s.error();
  EXPECT_TRUE(s->singular);
  EXPECT_NEAR(s->q[kB], deg_to_rad(-47), 1e-12);
  EXPECT_NEAR(s->q[kA], deg_to_rad(90), 1e-9);
  const ToolPose back = forward(m, s->q);
  EXPECT_LT((back.tip - p.tip).norm(), 1e-9);
  EXPECT_LT((back.axis - p.axis).norm(), 1e-12);
  // Near it the inverse is exact too, though B may swing far.
  q[kA] = deg_to_rad(90 - 1e-4);
  const ToolPose near = forward(m, q);
  const auto t = inverse(m, near, previous);
  ASSERT_TRUE(t) << t.error();
  EXPECT_FALSE(t->singular);
  EXPECT_LT((forward(m, t->q).tip - near.tip).norm(), 1e-9);
  // 1e-4 deg from the singularity B is ill-conditioned: the axis comes back within 1e-10.
  EXPECT_LT((forward(m, t->q).axis - near.axis).norm(), 1e-10);
}

TEST(Kinematics, BcTableSingularityAtBZeroKeepsC) {
  const Machine m = builtin("bc-table");
  JointVector q = JointVector::Zero();
  q << 30, -40, 50, 0, 0, deg_to_rad(75);
  const auto s = inverse(m, forward(m, q), q);
  ASSERT_TRUE(s) << s.error();
  EXPECT_TRUE(s->singular);
  EXPECT_NEAR(s->q[kC], deg_to_rad(75), 1e-12);
  EXPECT_LT((s->q.head<3>() - q.head<3>()).norm(), 1e-9);
}

TEST(Kinematics, ContinuousAxisCrossesPlusMinus180Smoothly) {
  // B of ab-table is unlimited: a path turning B from 170 to 190 deg keeps going past 180.
  const Machine m = builtin("ab-table");
  JointVector previous = JointVector::Zero();
  previous[kA] = deg_to_rad(20);
  previous[kB] = deg_to_rad(170);
  for (double b = 170; b <= 190.0001; b += 2) {
    JointVector q = previous;
    q[kB] = deg_to_rad(b);
    const auto s = inverse(m, forward(m, q), previous);
    ASSERT_TRUE(s) << s.error();
    EXPECT_NEAR(units::rad_to_deg(s->q[kB]), b, 1e-9);
    previous = s->q;
  }
}

TEST(Kinematics, LimitedAxisStaysInsideItsLimits) {
  // head-head C is limited to +-360 deg. From B 30, C 350 the pose B 30, C 370 is out of reach;
  // of the two in reach (B 30, C 10 and B -30, C 190) the nearer one is taken.
  const Machine m = builtin("head-head");
  JointVector previous = JointVector::Zero();
  previous[kB] = deg_to_rad(30);
  previous[kC] = deg_to_rad(350);
  JointVector q = previous;
  q[kC] = deg_to_rad(370);
  const auto s = inverse(m, forward(m, q), previous);
  ASSERT_TRUE(s) << s.error();
  EXPECT_NEAR(units::rad_to_deg(s->q[kB]), -30, 1e-9);
  EXPECT_NEAR(units::rad_to_deg(s->q[kC]), 190, 1e-9);
  // With B fixed by a tighter previous pose the other one: B 30, C 10.
  previous[kC] = deg_to_rad(20);
  const auto t = inverse(m, forward(m, q), previous);
  ASSERT_TRUE(t) << t.error();
  EXPECT_NEAR(units::rad_to_deg(t->q[kC]), 10, 1e-9);
}

TEST(Kinematics, SolutionsOutsideTheLimitsAreSkipped) {
  // ab-table: A = 130, B = 10 and A = 50, B = 190 give the same tool axis; A is limited to
  // +-120 deg, so the second one is taken even from a previous pose next to the first.
  const Machine m = builtin("ab-table");
  JointVector q = JointVector::Zero();
  q[kA] = deg_to_rad(130);
  q[kB] = deg_to_rad(10);
  JointVector previous = q;
  previous[kB] = deg_to_rad(20);
  const auto s = inverse(m, forward(m, q), previous);
  ASSERT_TRUE(s) << s.error();
  EXPECT_NEAR(units::rad_to_deg(s->q[kA]), 50, 1e-9);
  EXPECT_NEAR(units::rad_to_deg(s->q[kB]), 190, 1e-9);
}

TEST(Kinematics, LimitViolationsNameTheAxisAndValue) {
  const Machine m = builtin("head-head");  // B limited to +-105 deg
  JointVector q = JointVector::Zero();
  q[kB] = deg_to_rad(110);
  const auto s = inverse(m, forward(m, q), q);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("needs B 110.0000 deg is outside its limits -105.0000 .. 105.0000 deg"), std::string::npos)
      << s.error();
  const Machine ab = builtin("ab-table");
  JointVector far = JointVector::Zero();
  far[kX] = 400;  // X is limited to +-300 mm
  const auto t = inverse(ab, forward(ab, far), far);
  ASSERT_FALSE(t);
  EXPECT_EQ(t.error(),
            "tool tip (400.0000, 0.0000, -100.0000) mm needs X 400.0000 mm is outside its "
            "limits -300.0000 .. 300.0000 mm");
}

TEST(Kinematics, NonUnitToolAxisIsRefused) {
  const Machine m = builtin("ab-table");
  ToolPose p;
  p.axis = Eigen::Vector3d(0, 0, 2);
  const auto s = inverse(m, p, JointVector::Zero());
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find("is not a unit vector"), std::string::npos);
}

TEST(Kinematics, ReachOfTheAbTableAndTheForkHead) {
  // ab-table, no offsets: the tip is at (X, Y, -L - Z) in the workpiece frame; its tool axis is
  // Rot_y(-B) Rot_x(-A) e_z, cos tilt = cos A cos B: B = 180 deg turns the workpiece over.
  const Machine ab = builtin("ab-table");
  const Reach r = reach(ab);
  EXPECT_TRUE(r.rotary_pose.isZero());
  const double lz = ab.tool_length_mm;
  EXPECT_TRUE(r.tip_min.isApprox(Eigen::Vector3d(ab.limits[kX].min, ab.limits[kY].min, -lz - ab.limits[kZ].max)));
  EXPECT_TRUE(r.tip_max.isApprox(Eigen::Vector3d(ab.limits[kX].max, ab.limits[kY].max, -lz - ab.limits[kZ].min)));
  EXPECT_NEAR(r.largest_tilt_rad, std::numbers::pi, 1e-9);
  // Fork head: tip (X, Y, Z - 150 - L) at B = C = 0; the tool axis tilts by |B| <= 105 deg.
  const Machine hh = builtin("head-head");
  const Reach h = reach(hh);
  const double below = 150 + hh.tool_length_mm;
  EXPECT_TRUE(h.tip_min.isApprox(Eigen::Vector3d(hh.limits[kX].min, hh.limits[kY].min, hh.limits[kZ].min - below)));
  EXPECT_TRUE(h.tip_max.isApprox(Eigen::Vector3d(hh.limits[kX].max, hh.limits[kY].max, hh.limits[kZ].max - below)));
  EXPECT_NEAR(h.largest_tilt_rad, units::deg_to_rad(105), 1e-9);
}

TEST(Options, InverseRefusesOptionsItCannotUse) {
  EXPECT_EQ(InverseOptions{}.invalid(), std::nullopt);
  InverseOptions o;
  o.singular_tolerance_rad = 0;
  EXPECT_EQ(o.invalid(), "singular_tolerance_rad 0 should be in (0, 0.1)");
  o = {};
  o.tool_length_mm = std::numeric_limits<double>::infinity();
  EXPECT_EQ(o.invalid(), "tool_length_mm inf should be finite (or NaN: the machine file's)");
  const Machine m = *load_machine("ab-table").machine;
  EXPECT_THROW((void)inverse(m, forward(m, JointVector::Zero()), JointVector::Zero(), o), std::invalid_argument);
}

}  // namespace
}  // namespace ndcomp::kin
