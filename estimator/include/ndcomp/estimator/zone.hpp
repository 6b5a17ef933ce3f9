#pragma once
/// Minimum-zone registration (PAPER.md): for every sample tau, the rigid transform M(tau) that
/// minimises xi(tau) = max over samples 0..tau of the distance from the actual tool tip to the
/// transformed ideal path. Samples arrive one at a time; a sample inside the current zone leaves
/// the optimum unchanged, so the minimax problem is solved again only when one falls outside, over
/// a small support set (linear-programming steps in a trust region with Newton steps on the
/// active set, after a Levenberg-Marquardt start while the zone is degenerate), and the result is
/// verified over all samples so far (blocks of samples bounded at once, then each sample by its
/// last foot, so that few exact foot computations are needed).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "ndcomp/estimator/ideal_path.hpp"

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
  double tolerance_mm = 1e-10;  ///< a sample counts as outside the zone beyond this
  std::size_t max_support = 16;
  /// Each rotation of M stays within this: a contour's registration is a small motion, and
  /// without a bound the first samples (a short line turns freely about itself) and curves with
  /// a symmetry (a turn by 180 deg maps them onto themselves) let M wander off.
  double max_rotation_rad = 0.0175;
};

class MinimumZone {
 public:
  /// A sample's residual and its first-order change with the solver's vector.
  struct Linear {
    double d = 0;
    Vec3 r = Vec3::Zero();
    Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();  ///< gradient of d
  };

  MinimumZone(const IdealPath& path, const ZoneOptions& options = {});

  /// The next actual tool tip; afterwards xi() and transform() are those of samples 0..this.
  void add(const Vec3& actual);
  /// Many tool tips at once: afterwards xi() and transform() are those of all samples, and the
  /// zones of the samples between are not computed (the whole path's zone, much faster).
  void add_all(const std::vector<Vec3>& actual);

  [[nodiscard]] double xi() const { return xi_; }
  [[nodiscard]] RigidTransform transform() const;
  [[nodiscard]] std::size_t resolves() const { return resolves_; }  ///< minimax solutions run
  [[nodiscard]] const std::vector<std::size_t>& support() const { return support_; }
  /// Distance of sample j to the ideal path under transform m (exact foot).
  [[nodiscard]] double distance(std::size_t j, const RigidTransform& m) const;

 private:
  struct Sample {
    Vec3 p;
    Foot foot;          ///< last foot (of M^-1 p on the ideal path), the next search's start
    Vec3 pair;          ///< kPaper: the fixed ideal point
    double reference = 0;  ///< a bound of its distance under reference_x_
  };
  struct Pose {  ///< M of a solver vector, with the factors of R
    double a, b, g;
    Eigen::Matrix3d ra, rb, rg, r;
    Vec3 t;
  };
  [[nodiscard]] Pose pose(const double* x) const;
  [[nodiscard]] Vec3 placed(const Pose& o, const Vec3& c) const;  ///< where M puts a point of the curve
  /// Where a sample's foot is looked for: on its branch (Newton from the last foot, inside the
  /// optimisation) or on the whole path (every distance that decides the zone).
  enum class Search { kBranch, kWholePath };
  /// The ideal point paired with s (its foot updated).
  Vec3 matched(Sample& s, const Pose& o, Search search) const;
  double evaluate(Sample& s, const Pose& o, Search search = Search::kWholePath) const;
  Linear linearise(Sample& s, const Pose& o) const;
  static constexpr int kRounds = 50;  ///< verification rounds of one re-solve
  double push(const Vec3& actual);      ///< stores a sample; its distance under the current M
  void solve(int rounds);
  void least_squares(const std::vector<std::size_t>& set, std::array<double, 6>& x);
  void minimax(const std::vector<std::size_t>& set, std::array<double, 6>& x, double& z);
  /// The largest on-branch distance of the set's samples under o, their feet into `feet` (the
  /// samples untouched).
  double worst_on_branch(const std::vector<std::size_t>& set, const Pose& o, std::vector<Foot>& feet) const;
  /// The feet of an accepted trial point become the set's samples' feet.
  void take_feet(const std::vector<std::size_t>& set, const std::vector<Foot>& feet);
  [[nodiscard]] RigidTransform from(const double* x) const;
  [[nodiscard]] bool within_bound(const std::array<double, 6>& x) const;
  /// Consecutive samples, for bounding many at once: the largest reference distance and a
  /// sphere holding the points of the curve those distances were taken to.
  static constexpr std::size_t kBlock = 64;
  struct Block {
    double reference = 0;
    Vec3 center = Vec3::Zero();
    double radius = 0;
    std::array<std::uint8_t, kBlock> order{};  ///< its samples by reference distance, largest first
  };
  [[nodiscard]] Vec3 ideal_point(const Sample& s) const;  ///< the matched point now held
  Block make_block(std::size_t first, const Pose& reference);
  /// kBlock consecutive blocks as one (its order unused): the largest reference and a sphere
  /// holding the blocks' spheres.
  [[nodiscard]] Block make_group(std::size_t first) const;
  void add_block(const Pose& reference);  ///< of the last kBlock samples, and its group when full
  /// The samples outside the zone z under x, with their distances.
  std::vector<std::pair<double, std::size_t>> verify(const std::array<double, 6>& x, double z);
  /// Takes the current M as the reference: every bound anew.
  void refresh_reference();

  const IdealPath& path_;
  ZoneOptions options_;
  double scale_;  ///< rotations enter the solver times this [mm]: comparable to translations
  double rotation_bound_;  ///< max_rotation_rad in the solver's units
  std::vector<Sample> samples_;
  std::vector<std::size_t> support_;
  std::array<double, 6> x_{};  ///< current M: rotations (times scale_) about the path's centre, T
  std::array<double, 6> reference_x_{};    ///< the M of the reference distances
  std::vector<Block> blocks_;              ///< of samples 0 .. kBlock * blocks_.size() - 1
  std::vector<Block> groups_;              ///< of blocks 0 .. kBlock * groups_.size() - 1
  std::size_t checked_ = 0;                ///< samples the last verification bounded one by one
  double xi_ = 0;
  std::size_t resolves_ = 0;
};

}  // namespace ndcomp::est
