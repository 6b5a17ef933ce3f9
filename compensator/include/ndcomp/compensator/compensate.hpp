#pragma once
/// Offline precompensation (DESIGN.md): predict the program on the machine model, measure the
/// errors against the ideal path of the ORIGINAL program, move every block end point of the
/// feed moves against the error found where the predicted tool passes that point (so that the
/// servo lag is taken care of by the path parameter, not by time), re-predict, and repeat.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/emitter/emitter.hpp"
#include "ndcomp/estimator/estimate.hpp"
#include "ndcomp/kinematics/machine.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/toolpath.hpp"
#include "ndcomp/predictor/path.hpp"

namespace ndcomp::comp {

enum class Objective {
  /// The part where it belongs and its form alike (the default): steps towards the ideal path
  /// itself, judged by the larger of the classical and the ND error's MAX, each as a share of
  /// the original program's.
  kPart,
  /// The datum-free error alone (form): towards the best-fit placement M C of the ideal path.
  /// The part is left where that placement puts it (Iteration::placement).
  kNd,
  kClassic,  ///< the classical error alone: towards the ideal path itself
};

/// How much worse than the original program a written one may be in any measure and still
/// count as no worse: the predictions' round-off, not a trade of one measure for another.
struct NeverWorse {
  double max_mm = 0.001;                            ///< ND, classical MAX [mm]
  double rms_share = 0.01;                          ///< ND, classical RMS, as a share of the original's
  double orientation_rad = 1.7453292519943295e-05;  ///< orientation MAX (0.001 deg)
};

struct CompensateOptions {
  Objective objective = Objective::kPart;
  NeverWorse never_worse;
  /// The design curve (`--ideal`): every prediction is measured against it in place of the
  /// program's own geometry (the caller keeps it); nullptr: the program's own.
  const est::IdealPath* ideal = nullptr;
  int max_iterations = 8;      ///< predictions after the first, at most
  double tolerance_mm = 1e-4;  ///< stop once the objective's MAX is below this: 10x finer than 4 written decimals
  double gain = 1.0;           ///< share of the measured error moved per iteration, in (0, 1.5]
  /// A prediction whose objective is up to this times the best one's is still stepped from
  /// (not reverted): the minimax ND MAX does not fall at every step (S-path on the end-to-end
  /// seed-3 machine: 94.8 % cut with 1.0 and 1.1, 97.0 % with 1.25; butterfly 96.7 / 96.6 /
  /// 97.6 %). A worse one reverts to the best corrections and halves the gain.
  double accept_worse_ratio = 1.25;
  /// Once the gain has been halved below this share of `gain`, no further step can improve:
  /// the compensation stops (Termination::kNoImprovement).
  double min_gain_share = 0.125;
  double cap_mm = 2.0;                    ///< largest total correction of one point's tool tip
  double cap_rad = 0.034906585039886591;  ///< and of its tool axis (2 deg), as the turn's size
  /// A correction that would take an axis beyond its limit is halved until it does not, at most
  /// this many times (then the point stays as programmed).
  int limit_halvings = 20;
  /// Turn the tool axis too (the rotary axes through inverse kinematics), or correct the tool tip
  /// alone (the rotary axes as programmed).
  bool correct_orientation = true;
  double turn_gain = 0.5;  ///< the tool axis' step as a share of the tool tip's
  /// Damping of the rotary axes' least squares for a turn of the tool axis: near a singular
  /// pose (the tool along a rotary axis) a turn is made at most 1 / (2 turn_damping) times
  /// over (10x), instead of swinging that axis round.
  double turn_damping = 0.05;
  /// Move each point by the whole tracking error found there (to the original command at that
  /// time, the lag along the path included) instead of the contour error: for comparison.
  bool invert_tracking = false;
  double smoothing_mm = 0.2;  ///< half-width of the triangular average of the step along the path
  /// A point is inserted inside a move where the error between its nodes strays from a straight
  /// line by more than this [mm] (0: never), no closer than `insert_spacing_mm` to a node, nor
  /// than the move runs in the machine's `interpolator.block_time` at its fastest.
  double insert_tolerance_mm = 0.001;
  double insert_spacing_mm = 0.02;
  /// A corrected junction must allow this share of the speed the original program passes it
  /// with; where it does not, the point is drawn halfway to its neighbours' line, for at most
  /// `max_junction_rounds` rounds per iteration (JunctionGuard).
  double junction_speed_share = 0.98;
  int max_junction_rounds = 8;
  /// Called after each prediction with its index and the most there will be.
  std::function<void(std::size_t iteration, std::size_t most)> progress;

  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

/// Figures of one prediction (iteration 0: the original program).
struct Iteration {
  double nd_max = 0, nd_rms = 0, classic_max = 0, classic_rms = 0;
  double orientation_max_rad = 0, orientation_rms_rad = 0;
  double form_error_mm = 0;  ///< 2 xi of the whole path
  /// The best-fit placement M of the ideal path on this prediction: how far the part would be
  /// moved (largest displacement over the path's points [mm]) and turned [rad] were only its
  /// form corrected.
  double placement_mm = 0, placement_rad = 0;
  /// The first measure in which this prediction is worse than the original's (beyond
  /// NeverWorse), as a sentence; empty where it is worse in none.
  std::string worse;
  double largest_correction_mm = 0;
  double largest_turn_rad = 0;  ///< of the tool axis
  std::size_t capped = 0;       ///< points held at the cap
  std::size_t at_limit = 0;     ///< points whose correction was reduced to keep an axis within its limits
  std::size_t inserted = 0;     ///< points inserted so far
  /// Why the corrected program could not be predicted (then the figures are infinite and the
  /// iteration counts as a much worse one); empty when it was.
  std::string not_predicted;
};

/// Why the compensation stopped.
enum class Termination {
  kToleranceReached,  ///< the best prediction's objective MAX is below CompensateOptions::tolerance_mm
  kMaxIterations,     ///< CompensateOptions::max_iterations predictions after the first were made
  kNoImprovement,     ///< the gain was halved below its least share: no step improved on the best
};
/// "tolerance", "iterations", "no improvement": the summary's `stopped`.
const char* to_string(Termination t);

struct Compensation {
  nc::Toolpath toolpath;   ///< the corrected moves
  emit::ProgramEdit edit;  ///< the corrected words
  std::vector<Iteration> iterations;
  std::size_t best = 0;  ///< the iteration whose corrections are kept (0: none, the original)
  /// Why the original is written back, where it is (best 0 after corrections were tried).
  std::string unchanged;
  std::size_t points = 0;  ///< points corrected (inserted ones included; iterations[best].inserted of them)
  Termination stopped = Termination::kMaxIterations;
  /// compensate_measured: the actual tool tip's lag behind the command in the model's
  /// prediction of the corrected program (lag_of), to set beside the log's.
  double model_lag_s = 0;
};

/// The ideal path every prediction of a program is measured against: its programmed tool tips
/// and axes on the machine.
est::IdealPath ideal_path(const pred::ProgrammedPath& programmed);
Expected<est::IdealPath> ideal_path(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m);

/// One prediction measured against an ideal path as the compensator measures it: the feed
/// moves' samples (rapids left out) under one placement of the ideal path (the form of the
/// whole contour). Iteration's correction counts are left 0.
struct Measurement {
  est::ToolSamples samples;
  est::Estimate estimate;  ///< per sample, in the order of `samples` (Detail::kFigures: none)
  Iteration figures;
  double duration_s = 0;  ///< of the whole program
};
/// What a measurement keeps of its samples' errors: every one (for plots), or their figures
/// alone (a prediction judged by them: each sample's errors let go in turn).
enum class Detail { kPerSample, kFigures };
/// `each` sees every sample measured (the feed moves'), in order, as the estimate's samples.
Expected<Measurement> measure(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                              const est::IdealPath& ideal,
                              const std::function<void(const kin::TraceSample&)>& each = {},
                              Detail detail = Detail::kPerSample);
/// The same measurement of samples from elsewhere (a measured trace); `duration_s` is reported.
Measurement measure_samples(const est::IdealPath& ideal, est::ToolSamples samples, double duration_s,
                            Detail detail = Detail::kPerSample);

/// Fails with `file:line: error: ...` where a corrected point leaves the machine's reach. The
/// corrected words are written in each block's own units and distance mode (G20/G21, G90/G91).
/// Throws std::invalid_argument where options.invalid() (a contract violation).
Expected<Compensation> compensate(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                                  const CompensateOptions& options = {});

struct MeasuredRun;
/// The machine in the loop: `ran` (the program the machine ran: the original, or the program
/// an earlier step wrote) corrected one step further against the errors `run` (its log,
/// measured_run) shows against `ideal` (the ORIGINAL program's ideal path, or its design
/// curve). Each of ran's points is placed on `ideal` at the nearest point walked to from the
/// point before; the machine model serves as the sensitivity only (inverse kinematics, the
/// junction guard) and as the safety check: the corrected program is predicted on it.
/// iterations[0] holds the figures measured from the log, iterations[1] the model's prediction
/// of the corrected program (not judged against the log's: another source). The original is
/// written back (best 0) where the log's errors are within the tolerance already, or where the
/// model cannot predict the corrected program (`unchanged` says why).
Expected<Compensation> compensate_measured(const nc::Program& ran, const nc::Toolpath& tp, const kin::Machine& m,
                                           const est::IdealPath& ideal, const MeasuredRun& run,
                                           const CompensateOptions& options = {});

/// Decimals at least of every corrected word: 4 (0.1 um, 0.0001 deg), 5 in a program that uses
/// inch (0.25 um); in the source's own style otherwise, and a source in whole millimetres
/// ("X20") would round the corrections away.
int corrected_decimals(const nc::Toolpath& tp);

/// The corrected program's text: the program with the compensation's edits, `header` lines
/// as a comment after its opening lines.
std::string corrected_text(const nc::Program& program, const Compensation& c, std::vector<std::string> header = {});

}  // namespace ndcomp::comp
