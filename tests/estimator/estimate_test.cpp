// Per-sample errors: consistency with an independent recomputation, rigid invariance through the
// whole estimate, known zones (helix, spatial curve) against brute force, orientation, the
// classical estimators, the paper's matching and the whole-path evaluation.
#include "ndcomp/estimator/estimate.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

#include "brute_force.hpp"

namespace ndcomp::est {
namespace {

constexpr double kPi = std::numbers::pi;

Vec3 helix(double a) { return Vec3(25 * std::cos(a), 25 * std::sin(a), 4 * a); }
Vec3 spatial(double u) {  // a non-planar curve of varying curvature
  return Vec3(120 * u, 20 * std::sin(3 * u) + 5 * u * u, 8 * std::cos(2 * u) + 3 * std::sin(5 * u));
}

/// Unit normal of a curve given as a function, by central differences of its tangent.
template <typename F>
Vec3 normal_of(F curve, double u, double h = 1e-4) {
  const Vec3 t0 = (curve(u) - curve(u - h)).normalized(), t1 = (curve(u + h) - curve(u)).normalized();
  return (t1 - t0).normalized();
}

TEST(Estimate, NdErrorAgreesWithAnIndependentRecomputation) {
  // A spatial curve; the actual path deviates along the normal by a profile, lags, and is moved
  // rigidly. At every 25th sample: nd is the distance from P_a to M(tau) C, and P_a + e lies on
  // M(tau) C (PAPER.md's estimation accuracy).
  std::vector<Vec3> ideal;
  for (int i = 0; i <= 300; ++i) ideal.push_back(spatial(i / 300.0));
  const IdealPath path(ideal, {});
  RigidTransform moved;
  moved.rx = 0.002;
  moved.rz = -0.003;
  moved.t = Vec3(0.2, -0.1, 0.05);
  ToolSamples s;
  for (int i = 0; i <= 3000; ++i) {
    const double u = std::clamp((i - 15) / 3000.0, 0.0, 1.0);
    const double bump = 0.02 * std::sin(9 * kPi * u) * u;
    s.actual.push_back(moved.apply(spatial(u) + bump * normal_of(spatial, u)));
  }
  const Estimate e = estimate(path, s);
  double worst_nd = 0, worst_on = 0;
  for (std::size_t k = 0; k < s.actual.size(); k += 25) {
    const SampleError& r = e.samples[k];
    worst_nd = std::max(worst_nd, std::fabs(r.nd - brute_distance(path, r.m, s.actual[k])));
    worst_on = std::max(worst_on, brute_distance(path, r.m, s.actual[k] + r.e));
    EXPECT_LE(r.nd, r.xi + 1e-9) << k;  // M(tau) holds sample tau inside its zone
  }
  fmt::print("[ estimate ] nd vs recomputed: {:.2e} mm; P_a + e off M C: {:.2e} mm\n", worst_nd, worst_on);
  EXPECT_LT(worst_nd, 1e-8);
  EXPECT_LT(worst_on, 1e-8);
}

TEST(Estimate, RigidMotionOfPathAndToolAxisHasNoNdOrOrientationError) {
  std::vector<Vec3> ideal, axes;
  for (const double a : dense_params(helix, 0, 4 * kPi, 1e-8)) {
    ideal.push_back(helix(a));
    axes.push_back(Vec3(0.2 * std::cos(a), 0.2 * std::sin(a), 1).normalized());
  }
  const IdealPath path(ideal, axes);
  RigidTransform moved;
  moved.rx = -0.004;
  moved.ry = 0.003;
  moved.rz = 0.002;
  moved.t = Vec3(-0.25, 0.3, 0.1);
  ToolSamples s;
  for (int i = 0; i <= 4000; ++i) {
    const double a = std::max(0.0, 4 * kPi * (i - 30) / 4000.0);
    s.actual.push_back(moved.apply(helix(a)));
    s.actual_axis.push_back(moved.rotation() * Vec3(0.2 * std::cos(a), 0.2 * std::sin(a), 1).normalized());
  }
  const Estimate e = estimate(path, s);
  double nd = 0, orientation = 0, classic = 0;
  for (std::size_t k = 0; k < e.samples.size(); ++k) {
    const SampleError& r = e.samples[k];
    nd = std::max(nd, r.nd);
    classic = std::max(classic, r.classic);
    // The first samples, on a short arc, leave M's turn about it undetermined, and with it the
    // orientation error; a quarter turn fixes it.
    if (k > 1000) orientation = std::max(orientation, r.orientation_rad);
  }
  fmt::print("[ estimate ] rigid helix: nd {:.2e} mm, orientation {:.2e} rad, classical {:.3f} mm\n", nd, orientation,
             classic);
  EXPECT_LT(nd, 1e-6);
  EXPECT_LT(orientation, 1e-6);
  EXPECT_GT(classic, 0.3);
}

TEST(Estimate, KnownZoneOfAHelixWithARadialDeviation) {
  // Two turns; r = 25 + 0.02 sin(5 a): the deviation has no rigid part (no first harmonic, no
  // constant), so xi = 0.02 with the support at the peaks |sin 5a| = 1.
  const IdealPath path(dense_points(helix, -0.2 * kPi, 4.2 * kPi, 1e-8), {});
  ToolSamples s;
  std::vector<double> angle;
  for (int i = 0; i <= 4000; ++i) {
    const double a = 4 * kPi * i / 4000;
    const double r = 25 + 0.02 * std::sin(5 * a);
    angle.push_back(a);
    s.actual.emplace_back(r * std::cos(a), r * std::sin(a), 4 * a);
  }
  const Estimate e = estimate(path, s);
  EXPECT_NEAR(e.xi, 0.02, 2e-6);
  ASSERT_FALSE(e.support.empty());
  for (std::size_t j : e.support) EXPECT_GT(std::fabs(std::sin(5 * angle[j])), 0.999) << j;
}

TEST(Estimate, ZoneOfASpatialCurveIsTheBruteForceMinimum) {
  // A normal deviation profile with a rigid part: random restarts of a compass search over the
  // six degrees of freedom (distances by brute force) find no smaller zone.
  std::vector<Vec3> ideal;
  for (int i = 0; i <= 120; ++i) ideal.push_back(spatial(i / 120.0));
  const IdealPath path(ideal, {});
  ToolSamples s;
  for (int i = 0; i <= 150; ++i) {
    const double u = i / 150.0;
    const double dev = 0.03 * std::cos(11 * u) + 0.01 * u;
    s.actual.push_back(spatial(u) + dev * normal_of(spatial, u) + Vec3(0.05, 0, 0));
  }
  const Estimate e = estimate(path, s);
  auto zone = [&](const RigidTransform& m) {
    double xi = 0;
    for (const Vec3& p : s.actual) xi = std::max(xi, path.foot(m.rotation().transpose() * (p - m.t)).distance);
    return xi;
  };
  EXPECT_NEAR(zone(e.m), e.xi, 1e-9);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> rot(-1e-3, 1e-3), shift(-0.05, 0.05);
  double best = std::numeric_limits<double>::infinity();
  for (int start = 0; start < 8; ++start) {  // about the identity and about the result
    RigidTransform m = start % 2 ? e.m : RigidTransform{};
    m.rx += rot(rng);
    m.ry += rot(rng);
    m.rz += rot(rng);
    m.t += Vec3(shift(rng), shift(rng), shift(rng));
    double f = zone(m), step = 0.05;
    while (step > 1e-7) {
      bool better = false;
      for (int k = 0; k < 6 && !better; ++k) {
        for (const double sign : {-1.0, 1.0}) {
          RigidTransform c = m;
          if (k < 3)
            (k == 0 ? c.rx : k == 1 ? c.ry : c.rz) += sign * step / 100;
          else
            c.t[k - 3] += sign * step;
          if (const double fc = zone(c); fc < f) {
            m = c;
            f = fc;
            better = true;
            break;
          }
        }
      }
      if (!better) step /= 2;
    }
    best = std::min(best, f);
  }
  fmt::print("[ estimate ] spatial curve: zone {:.9f} mm, best of random restarts {:.9f} mm\n", e.xi, best);
  EXPECT_GE(best, e.xi - 1e-9);
}

TEST(Estimate, KnownToolAxisDeviationIsTheOrientationError) {
  // The tool tip on the ideal path, the tool axis tilted 0.5 deg sideways (about the normal of
  // the plane of the tangent and the ideal axis).
  const std::vector<Vec3> ideal = dense_points(spatial, 0, 1, 1e-8);
  const IdealPath path(ideal, std::vector<Vec3>(ideal.size(), Vec3::UnitZ()));
  ToolSamples s;
  const double tilt = 0.5 * kPi / 180;
  for (int i = 0; i <= 1000; ++i) {
    const double u = i / 1000.0;
    const Vec3 tangent = (spatial(u + 1e-6) - spatial(u - 1e-6)).normalized();
    s.actual.push_back(spatial(u));
    s.actual_axis.push_back(Eigen::AngleAxisd(tilt, tangent.cross(Vec3::UnitZ()).normalized()) * Vec3::UnitZ());
  }
  const Estimate e = estimate(path, s);
  for (std::size_t k = 0; k < e.samples.size(); k += 50) {
    EXPECT_NEAR(e.samples[k].orientation_rad, tilt, 1e-6) << k;
  }
}

/// A path that comes back where it was: a pass along x at y = 0 with the tool axis tilted
/// +20 deg about x, and a second pass tilted -20 deg, `gap` beside it (0: on the same line),
/// run back towards x = 0 (after a turn) or again from x = 0 (after a rapid, a break). The tool
/// runs `off` (y, z) off each pass's command, its axis its own pass's tilted 0.3 deg more about
/// x. Its orientation error is 0.3 deg, not the 39.7 deg against the other pass's axis, and its
/// deviation under M = I leads back onto its own pass.
void expect_own_pass(double gap, bool again, const Vec3& off1, const Vec3& off2) {
  const double tilt = 20 * kPi / 180, extra = 0.3 * kPi / 180;
  auto axis_at = [](double angle) { return Vec3(0, std::sin(angle), std::cos(angle)); };
  auto x_of = [&](int pass, double f) { return pass == 0 || again ? 100 * f : 100 * (1 - f); };
  std::vector<Vec3> points, axes;
  std::vector<std::size_t> breaks;
  for (int i = 0; i <= 100; ++i) points.emplace_back(x_of(0, i / 100.0), 0, 0), axes.push_back(axis_at(tilt));
  if (again) {
    breaks.push_back(points.size());
  } else if (gap > 0) {
    points.emplace_back(100 + gap / 2, gap / 2, 0), axes.push_back(axis_at(0));
  }
  for (int i = 0; i <= 100; ++i) points.emplace_back(x_of(1, i / 100.0), gap, 0), axes.push_back(axis_at(-tilt));
  const IdealPath path(points, axes, {}, breaks);
  ToolSamples s;
  std::vector<double> own;  // each sample's own pass's tilt
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i <= 2000; ++i) {
      const Vec3 command(x_of(pass, i / 2000.0), pass == 0 ? 0 : gap, 0);
      s.command.push_back(command);
      s.actual.push_back(command + (pass == 0 ? off1 : off2));
      own.push_back(pass == 0 ? tilt : -tilt);
      s.actual_axis.push_back(axis_at(own.back() + extra));
    }
  }
  EstimateOptions whole;
  whole.final_only = true;
  const Estimate e = estimate(path, s, whole);
  const std::vector<Deviation> dev = deviations(path, s, RigidTransform{});
  std::size_t checked = 0;
  for (std::size_t k = 0; k < s.actual.size(); ++k) {
    const double x = s.actual[k].x();
    if (x < 1 || x > 99) continue;  // where the path turns, both passes are one
    ++checked;
    const SampleError& r = e.samples[k];
    EXPECT_NEAR(r.orientation_rad, extra, 1e-6) << k << " at x " << x;
    const Vec3 back = k <= 2000 ? Vec3(-off1) : Vec3(-off2);
    EXPECT_LT((dev[k].e - back).norm(), 1e-9) << k << " at x " << x;
    EXPECT_LT((path.axis(dev[k].foot.piece, dev[k].foot.u) - axis_at(own[k])).norm(), 1e-9) << k << " at x " << x;
  }
  EXPECT_EQ(checked, 2 * 1961u);
}

TEST(Estimate, OrientationAndDeviationAreOfTheToolsOwnPassWhereThePathComesBack) {
  {
    SCOPED_TRACE("0.1 mm beside itself, the tool on the other pass");
    expect_own_pass(0.1, false, Vec3(0, 0.1, 0), Vec3(0, -0.1, 0));
  }
  {
    SCOPED_TRACE("back along the same line");
    expect_own_pass(0, false, Vec3(0, 0, 0.05), Vec3(0, 0, 0.05));
  }
  {
    SCOPED_TRACE("the same line again, after a rapid");
    expect_own_pass(0, true, Vec3(0, 0.02, 0), Vec3(0, 0.02, 0));
  }
}

TEST(Estimate, ClassicalEstimatorsOnALineAndACircle) {
  // On a line both give the distance from the line; on a circle the three-point arc gives the
  // exact distance, the tangent estimate misses the sagitta of the tracking lag.
  const Vec3 a(0, 0, 0), c(1, 0, 0), b(2, 0, 0);
  EXPECT_NEAR(tangent_estimate(a, c, b, Vec3(0.7, 0.03, -0.04)), 0.05, 1e-12);
  EXPECT_NEAR(arc_estimate(a, c, b, Vec3(0.7, 0.03, -0.04)), 0.05, 1e-12);
  const double r = 10;
  auto on = [&](double t) { return Vec3(r * std::cos(t), r * std::sin(t), 3); };
  const Vec3 actual = Vec3(0, 0, 3) + (r - 0.02) * Vec3(std::cos(-0.05), std::sin(-0.05), 0);  // lags 0.5 mm
  EXPECT_NEAR(arc_estimate(on(-0.1), on(0), on(0.1), actual), 0.02, 1e-12);
  EXPECT_NEAR(arc_estimate(on(-0.1), on(0), on(0.1), actual + Vec3(0, 0, 0.01)), std::hypot(0.02, 0.01), 1e-12);
  const double tangent = tangent_estimate(on(-0.1), on(0), on(0.1), actual);
  EXPECT_NEAR(tangent, r - (r - 0.02) * std::cos(0.05), 1e-12);  // the error's normal part
  EXPECT_GT(std::fabs(tangent - 0.02), 0.01);
}

TEST(Estimate, PaperMatchingIsNeverBetterAndFinalHoldsOneTransform) {
  std::vector<Vec3> ideal;
  for (int i = 0; i <= 200; ++i) ideal.push_back(spatial(i / 200.0));
  const IdealPath path(ideal, {});
  ToolSamples s;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 0.005);
  for (int i = 0; i <= 800; ++i) {
    const double u = i / 800.0;
    s.actual.push_back(spatial(u) + Vec3(0.1 + noise(rng), noise(rng), 0.04 * u));
    s.command.push_back(spatial(std::min(1.0, u + 0.002)));
  }
  const Estimate zone = estimate(path, s);
  EstimateOptions paper;
  paper.zone.matching = Matching::kPaper;
  const Estimate fixed = estimate(path, s, paper);
  fmt::print("[ estimate ] zone xi {:.6f} mm, paper's fixed pairs {:.6f} mm\n", zone.xi, fixed.xi);
  EXPECT_LE(zone.xi, fixed.xi + 1e-9);
  EstimateOptions whole;
  whole.final_only = true;
  const Estimate final = estimate(path, s, whole);
  EXPECT_NEAR(final.xi, zone.xi, 1e-9);
  for (const SampleError& r : final.samples) {
    EXPECT_EQ(r.xi, final.xi);
    EXPECT_EQ(r.m.t, final.m.t);
    EXPECT_LE(r.nd, final.xi + 1e-9);
  }
  // The classical estimators see the command point: a lag along the path does not count.
  double tangent = 0;
  for (const SampleError& r : zone.samples) tangent = std::max(tangent, r.tangent_estimate);
  EXPECT_LT(tangent, 0.2);
  EXPECT_GT(tangent, 0.05);
}

TEST(Estimate, FinalFiguresOfAPathLongerThanAWindowAreTheKnownOnes) {
  // Two turns of the helix, r = 25 + 0.02 sin(5 a), in 70,000 samples (more than the window of
  // 65,536 the figures are taken in): the principal normal is radial, so every sample's
  // distance is |0.02 sin(5 a)| (the polyline's chord error is 1e-7 mm) under M = identity:
  // MAX 0.02, and over ten whole periods RMS 0.02 sqrt(N / 2 (N + 1)).
  const IdealPath path(dense_points(helix, -0.2 * kPi, 4.2 * kPi, 1e-7), {});
  ToolSamples s;
  constexpr int kN = 70000;
  for (int i = 0; i <= kN; ++i) {
    const double a = 4 * kPi * i / kN, r = 25 + 0.02 * std::sin(5 * a);
    s.actual.emplace_back(r * std::cos(a), r * std::sin(a), 4 * a);
    s.command.emplace_back(25 * std::cos(a), 25 * std::sin(a), 4 * a);
  }
  const FinalFigures f = final_figures(path, s);
  const double rms = 0.02 * std::sqrt(kN / (2.0 * (kN + 1)));
  EXPECT_NEAR(f.estimate.xi, 0.02, 2e-6);
  EXPECT_NEAR(f.stats.nd.max, 0.02, 1e-6);
  EXPECT_NEAR(f.stats.nd.rms, rms, 1e-6);
  EXPECT_NEAR(f.stats.classic.max, 0.02, 1e-6);
  EXPECT_NEAR(f.stats.classic.rms, rms, 1e-6);
  EXPECT_EQ(f.stats.orientation_rad.max, 0);  // no tool axis logged
  // The last sample (in the second window) 0.05 mm out, where sin(5 a) = 0: its classical error
  // is the largest, so the last window is counted.
  ToolSamples out = s;
  out.actual.back() += Vec3(0.05, 0, 0);
  EXPECT_NEAR(final_figures(path, out).stats.classic.max, 0.05, 1e-6);
}

}  // namespace
}  // namespace ndcomp::est
