#pragma once
/// The whole prediction: a resolved program on a machine -> interpolator -> servo drives ->
/// trace samples (command and actual axes, tool tip and tool axis through forward kinematics).

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/kinematics/trace.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/toolpath.hpp"
#include "ndcomp/predictor/interpolator.hpp"

namespace ndcomp::pred {

struct SimulationSummary {
  double duration_s = 0;
  std::size_t samples = 0;                                ///< interpolation periods simulated
  JointVector max_following_error = JointVector::Zero();  ///< |command - actual| [mm | rad]
  int feed_repairs = 0;  ///< passes in which the interpolator lowered the feed to meet a limit
};

struct SimulateOptions {
  /// The longest wait for the drives at an exact stop and at the end of the program, for the
  /// machine's in-position band [s].
  double max_settle_s = 1.0;
  /// Called every 4096 samples with the moves gone through and to go through, counted once in
  /// each pass: those of the feed repairs (one at least) and the samples' pass.
  std::function<void(std::size_t, std::size_t)> progress;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// Runs the prediction, handing every interpolation period's sample to `sink` in time order.
Expected<SimulationSummary> simulate(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                                     const std::function<void(const kin::TraceSample&)>& sink,
                                     const SimulateOptions& options = {});

}  // namespace ndcomp::pred
