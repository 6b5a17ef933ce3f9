#pragma once
// A vector field along the ideal path's runs: the errors a step is taken from, or the
// corrections averaged along the path.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "ndcomp/estimator/ideal_path.hpp"

namespace ndcomp::comp {

/// A vector field along each run of the ideal path, by length along it. Along runs, not pieces:
/// where the path turns sharply in short blocks (the butterfly's lobe tips) every block is a
/// piece of its own, and an average within pieces would average nothing there.
class ErrorProfile {
 public:
  /// From (place, value) pairs get(i), i < count, in any order.
  template <class Get>
  ErrorProfile(std::size_t run_count, std::size_t count, Get get) : runs_(run_count) {
    for (std::size_t i = 0; i < count; ++i) {
      const auto [place, value] = get(i);
      runs_[place.run].emplace_back(place.s, value);
    }
    for (auto& run : runs_) {
      std::stable_sort(run.begin(), run.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    }
  }

  /// The value where the tool passes place u of a run (linear between the samples around it);
  /// zero where no sample passed.
  [[nodiscard]] est::Vec3 at(std::uint32_t run, double u) const {
    const auto& p = runs_[run];
    if (p.empty()) return est::Vec3::Zero();
    const auto it = std::lower_bound(p.begin(), p.end(), u, [](const auto& e, double v) { return e.first < v; });
    if (it == p.begin()) return p.front().second;
    if (it == p.end()) return p.back().second;
    const auto& [u1, e1] = *it;
    const auto& [u0, e0] = *(it - 1);
    const double w = u1 > u0 ? (u - u0) / (u1 - u0) : 0.0;
    return e0 + w * (e1 - e0);
  }

  /// Averaged with triangular weights over +-half_width around f, within [lo, hi] of its run.
  [[nodiscard]] est::Vec3 smoothed(const est::PathPosition& f, double half_width, double lo, double hi) const {
    est::Vec3 sum = est::Vec3::Zero();
    double weight = 0;
    for (int i = -4; i <= 4; ++i) {
      const double u = f.s + half_width * i / 4.0;
      if (u < lo || u > hi) continue;
      const double c = 5 - std::abs(i);
      sum += c * at(f.run, u);
      weight += c;
    }
    return sum / weight;
  }

  /// Where the value between two places of a run strays farthest from the straight line
  /// between its values at them: (deviation, place); deviation 0 where no sample lies between.
  [[nodiscard]] std::pair<double, double> bulge(std::uint32_t run, double ua, double ub) const {
    const auto& p = runs_[run];
    const est::Vec3 ea = at(run, ua), eb = at(run, ub);
    std::pair<double, double> worst{0.0, ua};
    auto it = std::upper_bound(p.begin(), p.end(), ua, [](double v, const auto& e) { return v < e.first; });
    for (; it != p.end() && it->first < ub; ++it) {
      const double w = (it->first - ua) / (ub - ua);
      const double d = (it->second - (ea + w * (eb - ea))).norm();
      if (d > worst.first) worst = {d, it->first};
    }
    return worst;
  }

 private:
  std::vector<std::vector<std::pair<double, est::Vec3>>> runs_;
};

}  // namespace ndcomp::comp
