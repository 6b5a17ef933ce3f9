// The trust-region minimax solver on problems with a known answer: a rigid fit of exact data
// (nonlinear in the turn), a ball reached in steps no longer than the region, and the two ways
// it stops short.
#include "ndcomp/estimator/minimax.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <stdexcept>

#include "ndcomp/estimator/estimate.hpp"
#include "ndcomp/estimator/ideal_path.hpp"
#include "ndcomp/estimator/zone.hpp"

namespace ndcomp::est {
namespace {

/// max_j |f_j(x)| for f_j given with its Jacobian; the model is solved by minimize_max_norm.
class TermsProblem : public MinimaxProblem<SmallVector> {
 public:
  using Terms = std::function<std::vector<NormTerm>(const SmallVector&)>;
  explicit TermsProblem(Terms terms) : terms_(std::move(terms)) {}

  static double largest(const std::vector<NormTerm>& terms) {
    double v = 0;
    for (const NormTerm& t : terms) v = std::max(v, t.a.norm());
    return v;
  }
  Model model(const SmallVector& x, const NormMinimaxOptions& options) override {
    ++models;
    const std::vector<NormTerm> terms = terms_(x);
    Model m;
    m.value = largest(terms);
    m.step = minimize_max_norm(terms, options);
    m.lower_bound = m.step.lower_bound;
    return m;
  }
  double trial(const SmallVector& x) override { return largest(terms_(x)); }
  void accept_trial() override { ++accepted; }

  int models = 0;
  int accepted = 0;

 private:
  Terms terms_;
};

/// R(x0) u_j + (x1, x2, 0) - v_j: a turn about z and a shift in the plane.
std::vector<NormTerm> rigid_terms(const SmallVector& x, const std::vector<Eigen::Vector3d>& u,
                                  const std::vector<Eigen::Vector3d>& v) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(x[0], Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<NormTerm> terms(u.size());
  for (std::size_t j = 0; j < u.size(); ++j) {
    terms[j].a = r * u[j] + Eigen::Vector3d(x[1], x[2], 0) - v[j];
    terms[j].b = TermMatrix::Zero(3, 3);
    terms[j].b.col(0) = Eigen::Vector3d::UnitZ().cross(r * u[j]);
    terms[j].b(0, 1) = 1;
    terms[j].b(1, 2) = 1;
  }
  return terms;
}

/// |p_j - x|: the smallest ball around the points.
std::vector<NormTerm> ball_terms(const SmallVector& x, const std::vector<Eigen::Vector3d>& points) {
  std::vector<NormTerm> terms(points.size());
  for (std::size_t j = 0; j < points.size(); ++j) {
    terms[j].a = points[j] - x;
    terms[j].b = -TermMatrix::Identity(3, 3);
  }
  return terms;
}

const Eigen::Vector3d kCentre(1, 2, 3);
const std::vector<Eigen::Vector3d> kTetrahedron = {
    kCentre + Eigen::Vector3d(1, 1, 1), kCentre + Eigen::Vector3d(1, -1, -1), kCentre + Eigen::Vector3d(-1, 1, -1),
    kCentre + Eigen::Vector3d(-1, -1, 1)};

TEST(Minimax, FitsATurnAndAShiftOfExactDataFromFarAway) {
  // Four points turned by 0.7 rad and shifted: the fit undoes both, each model linear in the
  // turn only to first order.
  const std::vector<Eigen::Vector3d> u = {{10, 0, 0}, {0, 5, 1}, {-7, -3, 2}, {2, -8, -1}};
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Vector3d> v;
  for (const Eigen::Vector3d& p : u) v.push_back(r * p + Eigen::Vector3d(0.3, -0.2, 0));
  TermsProblem problem([&](const SmallVector& x) { return rigid_terms(x, u, v); });
  MinimaxOptions options;
  options.max_radius = 10;
  const MinimaxSummary<SmallVector> s = minimize_max<SmallVector>(problem, SmallVector::Zero(3), options);
  EXPECT_EQ(s.termination, MinimaxTermination::kCertified);
  EXPECT_NEAR(s.x[0], 0.7, 1e-10);
  EXPECT_NEAR(s.x[1], 0.3, 1e-9);
  EXPECT_NEAR(s.x[2], -0.2, 1e-9);
  EXPECT_LE(s.value, 1e-9);
  EXPECT_GT(s.steps, 2);  // a turn of 0.7 rad is not one linear step
  EXPECT_EQ(s.steps, problem.models);
}

TEST(Minimax, StepsNoLongerThanTheRegionOnTheWayToTheBall) {
  // The ball's centre 6 away along x, the region at most 1 wide: at least 6 steps, then the
  // circumsphere (radius sqrt 3).
  TermsProblem problem([](const SmallVector& x) { return ball_terms(x, kTetrahedron); });
  SmallVector start = kCentre + Eigen::Vector3d(6, 0, 0);
  const MinimaxSummary<SmallVector> s = minimize_max<SmallVector>(problem, start, MinimaxOptions{});
  EXPECT_TRUE(s.certified());
  EXPECT_GE(problem.accepted, 6);
  EXPECT_NEAR((s.x - kCentre).norm(), 0, 1e-9);
  EXPECT_NEAR(s.value, std::sqrt(3.0), 1e-9);
  EXPECT_LE(s.lower_bound, std::sqrt(3.0) + 1e-12);
}

TEST(Minimax, SaysWhereItStoppedShort) {
  const SmallVector start = kCentre + Eigen::Vector3d(6, 0, 0);
  {
    TermsProblem problem([](const SmallVector& x) { return ball_terms(x, kTetrahedron); });
    MinimaxOptions options;
    options.max_steps = 2;
    const MinimaxSummary<SmallVector> s = minimize_max<SmallVector>(problem, start, options);
    EXPECT_EQ(s.termination, MinimaxTermination::kStepLimit);
    EXPECT_EQ(s.steps, 2);
    EXPECT_NEAR((s.x - start).norm(), 2, 1e-6);  // two whole steps of the region
  }
  {
    // A model that promises what the true values never give: no step is taken.
    class Lying final : public TermsProblem {
     public:
      Lying() : TermsProblem([](const SmallVector& x) { return ball_terms(x, kTetrahedron); }) {}
      double trial(const SmallVector& x) override { return TermsProblem::trial(x) + 100; }
    } problem;
    const MinimaxSummary<SmallVector> s = minimize_max<SmallVector>(problem, start, MinimaxOptions{});
    EXPECT_EQ(s.termination, MinimaxTermination::kNoDescent);
    EXPECT_EQ(s.x, start);
    EXPECT_EQ(problem.accepted, 0);
    EXPECT_EQ(s.steps, 1);
  }
}

TEST(Options, TheEstimatorsOptionsNameTheFieldThatIsOutOfRange) {
  EXPECT_EQ(MinimaxOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(NormMinimaxOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(ZoneOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(EstimateOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(IdealPathOptions{}.invalid(), std::nullopt);
  MinimaxOptions m;
  m.max_radius = 0.5;
  EXPECT_EQ(m.invalid(), "max_radius 0.5 should be >= initial_radius");
  NormMinimaxOptions n;
  n.barrier_growth = 1;
  EXPECT_EQ(n.invalid(), "barrier_growth 1 should be > 1");
  EstimateOptions e;
  e.zone.certificate_mm = 0;
  EXPECT_EQ(e.invalid(), "certificate_mm 0 should be > 0");  // its zone's
  IdealPathOptions i;
  i.corner_angle_rad = 4;
  EXPECT_EQ(i.invalid(), "corner_angle_rad 4 should be in (0, pi]");
  // The entry points refuse them.
  TermsProblem problem([](const SmallVector& x) { return ball_terms(x, kTetrahedron); });
  EXPECT_THROW((void)minimize_max<SmallVector>(problem, SmallVector::Zero(3), m), std::invalid_argument);
  EXPECT_THROW((void)minimize_max_norm(ball_terms(SmallVector::Zero(3), kTetrahedron), n), std::invalid_argument);
  EXPECT_THROW(IdealPath({Vec3(0, 0, 0), Vec3(1, 0, 0)}, {}, i), std::invalid_argument);
  const IdealPath line({Vec3(0, 0, 0), Vec3(1, 0, 0)}, {});
  EXPECT_THROW(MinimumZone(line, e.zone), std::invalid_argument);
}

}  // namespace
}  // namespace ndcomp::est
