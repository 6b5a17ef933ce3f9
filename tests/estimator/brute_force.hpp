#pragma once
// An independent recomputation of the distance to a transformed ideal path, for the
// estimator's consistency tests.

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "ndcomp/estimator/ideal_path.hpp"
#include "ndcomp/estimator/zone.hpp"

namespace ndcomp::est {

/// Distance from p to the path transformed by m, independently of IdealPath::foot: a scan of
/// every piece in steps of 0.05 mm (at most 200 000), then golden-section search on every local
/// minimum of the scan that could hide the nearest point (within one step of the best).
inline double brute_distance(const IdealPath& path, const RigidTransform& m, const Vec3& p) {
  const Eigen::Matrix3d r = m.rotation();
  auto dist = [&](std::uint32_t piece, double u) { return (r * path.point(piece, u) + m.t - p).norm(); };
  double best = std::numeric_limits<double>::infinity();
  for (std::uint32_t c = 0; c < path.pieces(); ++c) {
    const double len = path.length(c);
    const int steps = std::clamp(static_cast<int>(len * 20), 2, 200000);
    std::vector<double> d(static_cast<std::size_t>(steps) + 1);
    for (int k = 0; k <= steps; ++k) d[static_cast<std::size_t>(k)] = dist(c, len * k / steps);
    const double lowest = *std::min_element(d.begin(), d.end()), step = len / steps;
    for (int k = 0; k <= steps; ++k) {
      const auto i = static_cast<std::size_t>(k);
      if (d[i] > lowest + step || (k > 0 && d[i - 1] < d[i]) || (k < steps && d[i + 1] < d[i])) continue;
      double a = len * std::max(0, k - 1) / steps, b = len * std::min(steps, k + 1) / steps;
      const double g = (std::sqrt(5.0) - 1) / 2;
      for (int it = 0; it < 200 && b - a > 1e-13; ++it) {
        const double x1 = b - g * (b - a), x2 = a + g * (b - a);
        if (dist(c, x1) < dist(c, x2)) b = x2;
        else a = x1;
      }
      best = std::min({best, d[i], dist(c, (a + b) / 2)});
    }
  }
  return best;
}

}  // namespace ndcomp::est
