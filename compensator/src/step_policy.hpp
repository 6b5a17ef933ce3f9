#pragma once
// Where the next step starts. Deliberately non-monotone: the minimax ND MAX does not fall at
// every step, so a prediction somewhat worse than the best is still stepped from (cf. Ceres'
// TrustRegionStepEvaluator).

#include <limits>

#include "ndcomp/compensator/compensate.hpp"

namespace ndcomp::comp {

class StepPolicy {
 public:
  enum class Verdict {
    kNewBest,       ///< better than every prediction before and worse than the original in nothing: kept, stepped from
    kStepFromHere,  ///< within accept_worse_ratio of the best: stepped from, not kept
    kRevertToBest,  ///< much worse: back to the best corrections, with half the gain
    kGiveUp,        ///< much worse with the gain already below its least share
  };

  explicit StepPolicy(const CompensateOptions& options) : options_(options), gain_(options.gain) {}

  /// The verdict on a prediction of this objective (lower is better); only one that is worse
  /// than the original in no measure (`worse_in_none`) may become the best.
  Verdict judge(double objective, bool worse_in_none) {
    if (objective < best_ && worse_in_none) {
      best_ = objective;
      return Verdict::kNewBest;
    }
    if (objective < options_.accept_worse_ratio * best_) return Verdict::kStepFromHere;
    gain_ /= 2;
    return gain_ < options_.min_gain_share * options_.gain ? Verdict::kGiveUp : Verdict::kRevertToBest;
  }

  /// The share of the measured error the next step moves.
  [[nodiscard]] double gain() const { return gain_; }

 private:
  const CompensateOptions& options_;  // must outlive the policy
  double gain_;
  double best_ = std::numeric_limits<double>::infinity();
};

}  // namespace ndcomp::comp
