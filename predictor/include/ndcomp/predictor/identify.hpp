#pragma once
/// Identification of the servo drives from a log of command and actual axis positions (the
/// controller's sampling export, in trace CSV columns): per axis, simulate the drive on the
/// logged command and fit chosen parameters by robust least squares on the actual position
/// (Ceres), from several starts; report the fit and write the machine file back with only the
/// fitted values changed.

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/kinematics/machine.hpp"
#include "ndcomp/kinematics/trace.hpp"
#include "ndcomp/predictor/servo.hpp"

namespace ndcomp::pred {

/// What is fitted by default: the position loop as the drive really runs it, and the load and
/// friction the machine really has. Not by default, because positions alone hardly tell them
/// apart from what is fitted: the velocity loop's gains (they scale with the inertia: only the
/// ratio shows), acceleration feed-forward (only (1 - share) times the inertia shows), viscous
/// friction (the velocity loop's integral cancels it except while the speed changes).
const std::vector<std::string_view>& default_fit_keys();

/// A drive structure identification can choose for an axis: the velocity loop PI (with the
/// file's integral time, or a typical 10 ms where the file has none) or P only, and a pure delay
/// before the drive (fitted in whole log periods) or none.
struct DriveStructure {
  bool integral = true;
  bool delay = false;
  [[nodiscard]] std::string name() const;  ///< "PI", "P", "PI + delay", "P + delay"
};

/// One structure fitted to an axis' log.
struct StructureFit {
  DriveStructure structure;
  double rms = 0;      ///< residual RMS [mm | rad]
  int parameters = 0;  ///< k: the values fitted, the integral time and the delay where there is one
  double delay_s = 0;  ///< the delay found [s]
  /// Schwarz's criterion n ln(RSS / n) + k ln n of the residuals [um | urad] over n samples: the
  /// structure with the least explains the log best for its parameters.
  double criterion = 0;
};

struct IdentifyOptions {
  std::vector<std::string> keys;  ///< servo keys to fit; empty: default_fit_keys()
  /// Fit every DriveStructure and keep, per axis, the one of the least criterion (its integral
  /// time and delay are written too); false: the file's structure.
  bool choose_structure = false;
  int starts = 3;  ///< the machine file's values, then scaled by 0.5 and 2
  int max_iterations = 60;
  /// Residuals beyond this many um (linear) or urad (rotary) count linearly (Huber loss).
  double robust_scale = 5.0;
  /// Called with the axes fitted so far and their number (0 first), one call at a time.
  std::function<void(std::size_t done, std::size_t axes)> progress;
  /// Nothing when every field is usable; else one sentence naming the field and its value.
  [[nodiscard]] std::optional<std::string> invalid() const;
};

struct FittedValue {
  std::string key;
  double start = 0;  ///< file units
  double value = 0;  ///< file units
  double sigma = 0;  ///< 1-sigma uncertainty, file units (NaN when not identifiable)
  /// Three sigma within 2 % of the value.
  [[nodiscard]] bool well_determined() const { return sigma == sigma && 3 * sigma <= 0.02 * std::abs(value); }
};

struct AxisFit {
  int axis = 0;
  std::vector<FittedValue> values;
  double rms_start = 0;  ///< residual RMS with the starting values [mm | rad]
  double rms = 0;        ///< after the fit
  int iterations = 0;    ///< of the best start
  /// How Ceres ended the final fit: `converged` (a tolerance reached) or not (the iteration
  /// limit, a failure), with Ceres' own words; "not fitted" where the file's values were kept.
  bool converged = false;
  std::string termination;
  DriveParameters fitted;
  /// With IdentifyOptions::choose_structure: every structure tried, the chosen one's index.
  std::vector<StructureFit> structures;
  std::size_t chosen = 0;
};

struct Identification {
  std::vector<AxisFit> axes;       ///< the axes that have a servo table and log columns
  std::vector<std::string> notes;  ///< axes left out, and why
  double log_duration_s = 0;
  std::size_t samples = 0;
  std::string log_file;  ///< the log's name, for the written machine's
};

/// Fits every axis that has a servo table and `_cmd`/`_act` columns in the log. The log must be
/// sampled at a constant period that is a whole multiple of the machine's servo period, and
/// start at rest.
Expected<Identification> identify(const kin::Machine& m, const kin::Trace& log, const IdentifyOptions& options = {});

/// The machine file's text with the fitted values (and a chosen structure's integral time and
/// delay) written over the old ones (keys the file did not have are added at the end of their
/// servo table), and its `name` saying it was identified and from which log; nothing else
/// changes.
std::string updated_machine_text(const std::string& text, const kin::Machine& m, const Identification& id);

}  // namespace ndcomp::pred
