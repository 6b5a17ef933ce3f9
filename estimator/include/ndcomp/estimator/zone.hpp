#pragma once
/// Minimum-zone registration (PAPER.md): for every sample tau, the rigid transform M(tau) that
/// minimises xi(tau) = max over samples 0..tau of the distance from the actual tool tip to the
/// transformed ideal path. Samples arrive one at a time; a sample inside the current zone leaves
/// the optimum unchanged, so the minimax problem is solved again only when one falls outside, over
/// a small support set, and the result is verified over all samples so far (blocks of samples
/// bounded at once, then each sample by its last foot, so that few exact foot computations are
/// needed).
///
/// Each solution is the trust-region solver of minimax.hpp on the registration: at the present
/// M, every distance is linearised with its foot sliding along the path (|r_j + B_j dx|, exact
/// for translations along a chord), the largest of those norms is minimised exactly
/// (norm_minimax.hpp), and the step is taken as far as the true largest distance falls. It
/// stops where the model proves that no step lowers the zone by more than `certificate_mm` (its
/// dual bound): the registration is then optimal to first order. The distances are convex in M
/// only up to the path's curvature, its corners and the rotations' second order, so this is not
/// a proof of the global minimum (README: where xi still falls). A solution from the previous M
/// that cannot be certified is solved again from the identity.
///
/// Where the samples leave a motion undetermined (a straight stretch turns about itself and
/// slides along itself; an arc turns about its axis), no distance changes with it to first
/// order: the model is solved without that direction (norm_minimax.hpp), so M stays as it was
/// along it. No other bound is put on M: where the samples determine a turn only weakly (the
/// first samples of a straight plunge), M turns as far as the zone gets smaller (up to 3.5 deg
/// on the S-path's first 25 samples, whose zone is then below 0.3 um).
///
/// xi() may fall from one sample to the next where a re-solve finds a better optimum than an
/// earlier one did, or after samples taken within accuracy_mm; estimate() makes the reported
/// zones non-decreasing.
///
/// A sample inside a corner of the path is at the smaller distance to either piece (not convex
/// in M): the model is solved with each choice for the nearest such sample.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ndcomp/estimator/ideal_path.hpp"
#include "ndcomp/estimator/minimax.hpp"
#include "ndcomp/estimator/norm_minimax.hpp"

namespace ndcomp::est {

/// M = [R T]: R = Rz(rz) Ry(ry) Rx(rx) [rad], T [mm]; maps the ideal path into the actual frame.
struct RigidTransform {
  double rx = 0, ry = 0, rz = 0;
  Vec3 t = Vec3::Zero();
  [[nodiscard]] Eigen::Matrix3d rotation() const;
  [[nodiscard]] Vec3 apply(const Vec3& p) const { return rotation() * p + t; }
};

enum class Matching {
  kZone,   ///< distance to the transformed curve: correspondences follow the transform (ISO 1101)
  kPaper,  ///< the paper's fixed pairs: each sample's nearest ideal point taken once, untransformed
};

struct ZoneOptions {
  Matching matching = Matching::kZone;
  double tolerance_mm = 1e-10;   ///< a sample counts as outside the zone beyond this
  double certificate_mm = 1e-9;  ///< a solution is optimal when no step lowers it by more
  /// A sample outside the zone by so little that the zone, kept where it is, stays within this
  /// of the last certified minimum is taken without a re-solve: the minimum zone of the samples
  /// so far can only have grown since, so the zone kept is within this of it.
  double accuracy_mm = 1e-7;
  std::size_t max_support = 16;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

class MinimumZone {
 public:
  MinimumZone(const IdealPath& path, const ZoneOptions& options = {});

  /// The next actual tool tip; afterwards xi() and transform() are those of samples 0..this.
  void add(const Vec3& actual);
  /// Many tool tips at once: afterwards xi() and transform() are those of all samples, and the
  /// zones of the samples between are not computed (the whole path's zone, much faster).
  void add_all(const std::vector<Vec3>& actual);

  /// The zone's half-width under transform(): within accuracy_mm of the minimum where the last
  /// re-solve was certified.
  [[nodiscard]] double xi() const { return xi_; }
  /// The last certified minimum zone: no placement holds the samples so far in a smaller one
  /// (to first order).
  [[nodiscard]] double lower_bound() const { return lower_; }
  [[nodiscard]] RigidTransform transform() const;
  [[nodiscard]] std::size_t resolves() const { return resolves_; }  ///< minimax solutions run
  /// Solutions that ended without the certificate (from the previous M and from the identity);
  /// their zone is then an upper bound of the minimum.
  [[nodiscard]] std::size_t uncertified() const { return uncertified_; }
  [[nodiscard]] const std::vector<std::size_t>& support() const { return support_; }
  /// Distance of sample j to the ideal path under transform m (exact foot).
  [[nodiscard]] double distance(std::size_t j, const RigidTransform& m) const;

 private:
  struct Sample {
    Vec3 p;
    Foot foot;             ///< last foot (of M^-1 p on the ideal path), the next search's start; kPaper: its pair
    double reference = 0;  ///< a bound of its distance under reference_x_
  };
  struct Pose {  ///< M of a solver vector, with the factors of R
    double a, b, g;
    Eigen::Matrix3d ra, rb, rg, r;
    Vec3 t;
  };
  [[nodiscard]] Pose pose(const double* x) const;
  [[nodiscard]] Vec3 placed(const Pose& o, const Vec3& c) const;  ///< where M puts a point of the curve
  /// A sample's residual M c - p at its foot and the residual's first-order change with the
  /// solver's vector (the foot sliding along its chord).
  struct Linear {
    Vec3 r = Vec3::Zero();
    Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
  };
  /// A sample's point in the ideal path's frame under o (o^-1 p).
  [[nodiscard]] Vec3 in_path_frame(const Vec3& p, const Pose& o) const;
  /// The ideal point paired with s (its foot updated: the nearest point of the whole path).
  Vec3 matched(Sample& s, const Pose& o) const;
  double evaluate(Sample& s, const Pose& o) const;
  /// Whether s lies beyond `edge` under o: its distance where it does (s.foot updated).
  std::optional<double> beyond(Sample& s, const Pose& o, double edge) const;
  Linear linearise(Sample& s, const Pose& o) const;                          ///< at its nearest point (s.foot updated)
  Linear linearise(const Sample& s, const Foot& foot, const Pose& o) const;  ///< at a given foot
  /// The other linearisation of a sample whose foot lies near a corner: on the neighbouring piece.
  struct Alternative {
    std::size_t k = 0;  ///< in the set
    Linear lin;
  };
  static constexpr std::size_t kCornerSamples = 1;
  /// The set's samples within `reach` of a corner and of the neighbouring piece, nearest first.
  std::vector<Alternative> alternatives(const std::vector<std::size_t>& set, const std::vector<Foot>& feet,
                                        const std::vector<Linear>& lin, const Pose& o, double reach) const;
  static constexpr int kRounds = 50;       ///< verification rounds of one re-solve
  static constexpr int kMaxSteps = 100;    ///< convex steps of one solution
  static constexpr double kMaxRadius = 1;  ///< of the steps' trust region [mm in the solver's units]
  double push(const Vec3& actual);         ///< stores a sample; its distance under the current M
  void solve(int rounds);
  /// M as the solver's vector: rotations (times scale_) about the path's centre, then T.
  using Placement = Eigen::Matrix<double, 6, 1>;
  class Registration;  ///< the problem minimize_max solves (minimax.hpp)
  /// The minimum zone of the set's samples, from x (their feet updated); the model's terms are
  /// the set's positions.
  MinimaxSummary<Placement> fit(const std::vector<std::size_t>& set, const Placement& x, const NormMinimax* hint);
  /// The largest distance of the set's samples under o, from the feet `feet` (updated).
  double worst(const std::vector<std::size_t>& set, const Pose& o, std::vector<Foot>& feet) const;
  [[nodiscard]] RigidTransform from(const double* x) const;
  /// Consecutive samples, for bounding many at once: the largest reference distance, a sphere
  /// holding the points of the curve those distances were taken to, and a sphere holding the
  /// residuals M_ref c - p themselves (consecutive samples' residuals differ little, so that
  /// the direction in which M moves them counts, not only how far).
  static constexpr std::size_t kBlock = 64;
  static constexpr std::size_t kParallelGroups = 8;  ///< verified in parallel from this many groups on
  struct Block {
    double reference = 0;
    Vec3 center = Vec3::Zero();
    double radius = 0;
    Vec3 residual = Vec3::Zero();
    double spread = 0;
    std::array<std::uint8_t, kBlock> order{};  ///< its samples by reference distance, largest first
  };
  Block make_block(std::size_t first, const Pose& reference);
  /// kBlock consecutive blocks as one (its order unused): the largest reference and spheres
  /// holding the blocks' spheres.
  [[nodiscard]] Block make_group(std::size_t first) const;
  void add_block(const Pose& reference);  ///< of the last kBlock samples, and its group when full
  /// The samples outside the zone z under x, with their distances.
  std::vector<std::pair<double, std::size_t>> verify(const Placement& x, double z);
  /// Takes the current M as the reference: every bound anew.
  void refresh_reference();

  const IdealPath& path_;
  ZoneOptions options_;
  double scale_;  ///< rotations enter the solver times this [mm]: comparable to translations
  std::vector<Sample> samples_;
  FootTracker pushed_;  ///< the feet of the samples as they are pushed
  std::vector<std::size_t> support_;
  std::vector<double> support_weights_;  ///< their multipliers in the last solution
  /// Samples taken without a re-solve since the last (the latest few, each the zone's largest
  /// distance when it came): they join the next re-solve's set.
  std::vector<std::size_t> taken_;
  static constexpr std::size_t kTakenKept = 4;
  Placement x_ = Placement::Zero();            ///< current M
  Placement reference_x_ = Placement::Zero();  ///< the M of the reference distances
  std::vector<Block> blocks_;                  ///< of samples 0 .. kBlock * blocks_.size() - 1
  std::vector<Block> groups_;                  ///< of blocks 0 .. kBlock * groups_.size() - 1
  std::size_t checked_ = 0;                    ///< samples the last verification bounded one by one
  double xi_ = 0;
  double lower_ = 0;
  std::size_t resolves_ = 0;
  std::size_t uncertified_ = 0;
};

}  // namespace ndcomp::est
