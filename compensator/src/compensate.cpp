#include "ndcomp/compensator/compensate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>

#include "corrected_program.hpp"
#include "error_profile.hpp"
#include "junction_guard.hpp"
#include "ndcomp/compensator/measured.hpp"
#include "ndcomp/core/options.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/estimator/estimate.hpp"
#include "ndcomp/predictor/path.hpp"
#include "ndcomp/predictor/simulate.hpp"
#include "node.hpp"
#include "step_policy.hpp"

namespace ndcomp::comp {
namespace {

/// The first measure in which `it` is worse than the original's (beyond the allowance), or empty.
std::string worse_than(const Iteration& it, const Iteration& original, const NeverWorse& allowed) {
  const struct {
    const char* name;
    double value, before, allowed;
    const char* unit;
    double scale;
  } measures[] = {
      {"ND MAX", it.nd_max, original.nd_max, original.nd_max + allowed.max_mm, "mm", 1},
      {"ND RMS", it.nd_rms, original.nd_rms, original.nd_rms * (1 + allowed.rms_share), "mm", 1},
      {"classical MAX", it.classic_max, original.classic_max, original.classic_max + allowed.max_mm, "mm", 1},
      {"classical RMS", it.classic_rms, original.classic_rms, original.classic_rms * (1 + allowed.rms_share), "mm", 1},
      {"orientation MAX", it.orientation_max_rad, original.orientation_max_rad,
       original.orientation_max_rad + allowed.orientation_rad, "deg", 1 / units::kRadPerDeg},
  };
  for (const auto& m : measures) {
    if (!(m.value <= m.allowed)) {
      return fmt::format("{} {:.6f} -> {:.6f} {}", m.name, m.before * m.scale, m.value * m.scale, m.unit);
    }
  }
  return {};
}

/// What the compensation minimises, of one prediction (lower is better); `original` is
/// iteration 0's.
double objective_of(Objective objective, const Iteration& it, const Iteration& original) {
  switch (objective) {
    case Objective::kNd:
      return it.nd_max;
    case Objective::kClassic:
      return it.classic_max;
    case Objective::kPart:
      break;
  }
  auto share = [](double value, double before) { return before > 0 ? value / before : value; };
  return std::max(share(it.classic_max, original.classic_max), share(it.nd_max, original.nd_max));
}

}  // namespace

est::IdealPath ideal_path(const pred::ProgrammedPath& programmed) {
  return {programmed.tips, programmed.axes, {}, programmed.breaks};
}

Expected<est::IdealPath> ideal_path(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m) {
  auto path = pred::build_path(program, tp, m);
  if (!path) return path.failure();
  const pred::ProgrammedPath programmed = pred::programmed_path(m, *path);
  if (programmed.tips.empty()) return pred::no_feed_moves(program.file);
  return ideal_path(programmed);
}

Expected<Measurement> measure(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                              const est::IdealPath& ideal, const std::function<void(const kin::TraceSample&)>& each,
                              Detail detail) {
  // Without a feed move there is no path to hold against the ideal one.
  const bool feeds = std::any_of(tp.moves.begin(), tp.moves.end(), [](const nc::Move& mv) {
    return mv.kind != nc::MoveKind::kRapid && mv.kind != nc::MoveKind::kDwell;
  });
  if (!feeds) return pred::no_feed_moves(program.file);
  est::ToolSamples samples;
  const auto summary = pred::simulate(program, tp, m, [&](const kin::TraceSample& s) {
    if (s.rapid) return;
    samples.add(s);
    if (each) each(s);
  });
  if (!summary) return summary.failure();
  return measure_samples(ideal, std::move(samples), summary->duration_s, detail);
}

Measurement measure_samples(const est::IdealPath& ideal, est::ToolSamples samples, double duration_s, Detail detail) {
  Measurement out;
  out.samples = std::move(samples);
  out.duration_s = duration_s;
  // One placement of the ideal path: the form of the whole contour.
  est::ErrorStats st;
  if (detail == Detail::kPerSample) {
    est::EstimateOptions eo;
    eo.final_only = true;
    out.estimate = est::estimate(ideal, out.samples, eo);
    st = est::error_stats(out.estimate.samples);
  } else {
    est::FinalFigures f = est::final_figures(ideal, out.samples);
    st = f.stats;
    out.estimate = std::move(f.estimate);
  }
  Iteration& it = out.figures;
  it.nd_max = st.nd.max;
  it.nd_rms = st.nd.rms;
  it.classic_max = st.classic.max;
  it.classic_rms = st.classic.rms;
  it.orientation_max_rad = st.orientation_rad.max;
  it.orientation_rms_rad = st.orientation_rad.rms;
  it.form_error_mm = 2 * out.estimate.xi;
  const est::RigidTransform& placement = out.estimate.m;
  it.placement_rad = Eigen::AngleAxisd(placement.rotation()).angle();
  for (std::uint32_t piece = 0; piece < ideal.pieces(); ++piece) {
    for (const double u : {0.0, ideal.length(piece)}) {
      const Vec3 p = ideal.point(piece, u);
      it.placement_mm = std::max(it.placement_mm, (placement.apply(p) - p).norm());
    }
  }
  return out;
}

const char* to_string(Termination t) {
  switch (t) {
    case Termination::kToleranceReached:
      return "tolerance";
    case Termination::kMaxIterations:
      return "iterations";
    case Termination::kNoImprovement:
      break;
  }
  return "no improvement";
}

std::optional<std::string> CompensateOptions::invalid() const {
  if (max_iterations < 0) return out_of_range("max_iterations", max_iterations, ">= 0");
  if (!(tolerance_mm >= 0)) return out_of_range("tolerance_mm", tolerance_mm, ">= 0");
  if (!(gain > 0 && gain <= 1.5)) return out_of_range("gain", gain, "in (0, 1.5]");
  if (!(accept_worse_ratio >= 1)) return out_of_range("accept_worse_ratio", accept_worse_ratio, ">= 1");
  if (!(min_gain_share > 0 && min_gain_share <= 1)) return out_of_range("min_gain_share", min_gain_share, "in (0, 1]");
  if (!(cap_mm > 0)) return out_of_range("cap_mm", cap_mm, "> 0");
  if (!(cap_rad > 0)) return out_of_range("cap_rad", cap_rad, "> 0");
  if (limit_halvings < 0) return out_of_range("limit_halvings", limit_halvings, ">= 0");
  if (!(turn_gain >= 0)) return out_of_range("turn_gain", turn_gain, ">= 0");
  if (!(turn_damping > 0)) return out_of_range("turn_damping", turn_damping, "> 0");
  if (!(smoothing_mm > 0)) return out_of_range("smoothing_mm", smoothing_mm, "> 0");
  if (!(insert_tolerance_mm >= 0)) return out_of_range("insert_tolerance_mm", insert_tolerance_mm, ">= 0");
  if (!(insert_spacing_mm > 0)) return out_of_range("insert_spacing_mm", insert_spacing_mm, "> 0");
  if (!(junction_speed_share >= 0 && junction_speed_share <= 1)) {
    return out_of_range("junction_speed_share", junction_speed_share, "in [0, 1]");
  }
  if (max_junction_rounds < 0) return out_of_range("max_junction_rounds", max_junction_rounds, ">= 0");
  if (!(never_worse.max_mm >= 0)) return out_of_range("never_worse.max_mm", never_worse.max_mm, ">= 0");
  if (!(never_worse.rms_share >= 0)) return out_of_range("never_worse.rms_share", never_worse.rms_share, ">= 0");
  if (!(never_worse.orientation_rad >= 0)) {
    return out_of_range("never_worse.orientation_rad", never_worse.orientation_rad, ">= 0");
  }
  return std::nullopt;
}

namespace {

/// The loop of predictions and steps of one compensation (compensate()).
class Compensator {
 public:
  Compensator(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
              const CompensateOptions& options, const est::IdealPath& ideal, const NodePlacement& placement,
              const JunctionGuard& guard)
      : program_(program),
        tp_(tp),
        m_(m),
        options_(options),
        ideal_(ideal),
        placement_(placement),
        guard_(guard),
        corrected_(program, tp, m, options),
        policy_(options),
        // The tool axis is turned only where the program names a rotary axis to turn it with.
        turn_axis_(options.correct_orientation &&
                   (programmed_axis(tp, kin::kA) || programmed_axis(tp, kin::kB) || programmed_axis(tp, kin::kC))),
        nodes_(placement.at_block_ends()),
        best_nodes_(nodes_) {}

  Expected<Compensation> run() {
    for (int k = 0; k <= options_.max_iterations; ++k) {
      std::vector<std::size_t> at;
      auto corrected = corrected_.toolpath(nodes_, at);
      if (!corrected) return corrected.failure();
      Prediction p = predict_and_measure(*corrected);  // a program that cannot be predicted is much worse
      if (k == 0 && !p.figures.not_predicted.empty()) return Error{p.figures.not_predicted};
      const Iteration& it = summarize(std::move(p.figures));
      switch (policy_.judge(objective_of(options_.objective, it, out_.iterations.front()), it.worse.empty())) {
        case StepPolicy::Verdict::kNewBest:
          step_from(std::move(p));
          keep_as_best(std::move(*corrected));
          break;
        case StepPolicy::Verdict::kStepFromHere:
          step_from(std::move(p));
          break;
        case StepPolicy::Verdict::kRevertToBest:
          revert_to_best();
          break;
        case StepPolicy::Verdict::kGiveUp:
          return finish(Termination::kNoImprovement);
      }
      if (tolerance_reached()) return finish(Termination::kToleranceReached);
      if (k == options_.max_iterations) break;
      take_step(k == 0);
    }
    return finish(Termination::kMaxIterations);
  }

  /// One step from a measurement of the program on the machine (its log) in place of a
  /// prediction; the step's program is predicted on the model as its safety check.
  Expected<Compensation> step_from_log(const MeasuredRun& run) {
    Measurement measured = measure_samples(ideal_, run.samples, run.duration_s, Detail::kFigures);
    summarize(measured.figures);
    step_from({measured.figures, std::move(measured.samples), measured.estimate.m});
    keep_as_best(tp_);
    if (tolerance_reached()) return finish(Termination::kToleranceReached);
    take_step(false);  // the tool tip and axis together: the next log shows both
    std::vector<std::size_t> at;
    auto corrected = corrected_.toolpath(nodes_, at);
    if (!corrected) return corrected.failure();
    Prediction next = predict_and_measure(*corrected);
    out_.model_lag_s = lag_of(next.samples.command, next.samples.actual, m_.interpolator.period_s, 0.5);
    const std::string not_predicted = next.figures.not_predicted;
    summarize(std::move(next.figures), false);
    if (!not_predicted.empty()) {
      out_.unchanged = fmt::format("the corrected program cannot be predicted on the model: {}", not_predicted);
      return finish(Termination::kMaxIterations);
    }
    keep_as_best(std::move(*corrected));
    return finish(Termination::kMaxIterations);
  }

 private:
  /// One prediction of the corrected program, measured against the ideal path.
  struct Prediction {
    Iteration figures;  ///< infinite, with `not_predicted`, where it could not be predicted
    est::ToolSamples samples;
    est::RigidTransform placement;  ///< the ideal path's best fit on it
  };
  /// What the next step is taken from: a prediction, and where the ideal path is held for it.
  struct Base {
    std::shared_ptr<const est::ToolSamples> samples;  ///< shared with the best's where it is the best
    est::RigidTransform target;                       ///< identity, or (ND) the best fit of the ideal path on it
  };
  /// The errors a step moves the nodes against, along the ideal path.
  struct Errors {
    ErrorProfile tip;   ///< of the tool tip (or, inverting the tracking, to the original command)
    ErrorProfile axis;  ///< of the tool axis (empty where it is not turned)
  };

  Prediction predict_and_measure(const nc::Toolpath& corrected) const {
    Prediction p;
    auto measured = measure(program_, corrected, m_, ideal_, {}, Detail::kFigures);
    if (!measured) {
      // The corrected program cannot be run as planned (the interpolator cannot keep an axis
      // within its limits where the correction bends the path).
      constexpr double kInf = std::numeric_limits<double>::infinity();
      p.figures.not_predicted = measured.error();
      p.figures.nd_max = p.figures.nd_rms = p.figures.classic_max = p.figures.classic_rms = kInf;
      p.figures.orientation_max_rad = p.figures.orientation_rms_rad = p.figures.form_error_mm = kInf;
      return p;
    }
    p.figures = measured->figures;
    p.samples = std::move(measured->samples);
    p.placement = measured->estimate.m;
    return p;
  }

  /// One step from the base: nodes inserted where the error bends, each moved against the
  /// error around it, the corrections averaged along the path, bounded, and no junction slowed.
  /// `first`: the tool tip waits for the tool axis' first turn.
  void take_step(bool first) {
    const Errors errors = errors_of(base_);
    nodes_ = placement_.inserted_where_the_error_bends(std::move(nodes_), errors.tip, options_);
    step_nodes_against_the_error(errors, first);
    smooth_corrections_along_the_path();
    bound_to_caps_and_axis_limits();
    guard_.relax_slowed_junctions(nodes_, corrected_);
  }

  /// The prediction's figures with the corrections that made it, judged against the original's
  /// (`judged`).
  const Iteration& summarize(Iteration it, bool judged = true) {
    for (const Node& n : nodes_) {
      it.largest_correction_mm = std::max(it.largest_correction_mm, n.correction.norm());
      it.largest_turn_rad = std::max(it.largest_turn_rad, n.turn.norm());
      it.capped += n.correction.norm() >= options_.cap_mm - 1e-12 || n.turn.norm() >= options_.cap_rad - 1e-12 ? 1 : 0;
      it.inserted += n.fraction < 1 ? 1 : 0;
      it.at_limit += n.at_limit ? 1 : 0;
    }
    if (judged) it.worse = worse_than(it, out_.iterations.empty() ? it : out_.iterations.front(), options_.never_worse);
    out_.iterations.push_back(std::move(it));
    if (options_.progress)
      options_.progress(out_.iterations.size() - 1, static_cast<std::size_t>(options_.max_iterations));
    return out_.iterations.back();
  }

  void step_from(Prediction p) {
    // Towards the ideal path itself (part, classic), or placed where this prediction fits it
    // best (ND). Measured against holding the uncompensated path's placement: S-path ND MAX
    // 0.0071 against 0.0141 mm after 8 iterations.
    if (options_.objective == Objective::kNd) base_.target = p.placement;
    base_.samples = std::make_shared<const est::ToolSamples>(std::move(p.samples));
  }

  void keep_as_best(nc::Toolpath corrected) {
    out_.best = out_.iterations.size() - 1;
    out_.toolpath = std::move(corrected);
    best_nodes_ = nodes_;
    best_ = base_;
    // The original program's command tool tips, in time.
    if (out_.best == 0 && options_.invert_tracking) reference_tips_ = base_.samples->command;
  }

  void revert_to_best() {
    nodes_ = best_nodes_;
    base_ = best_;
  }

  [[nodiscard]] bool tolerance_reached() const {
    const Iteration& b = out_.iterations[out_.best];
    const double reached_mm = options_.objective == Objective::kNd ? b.nd_max : std::max(b.nd_max, b.classic_max);
    return reached_mm <= options_.tolerance_mm;
  }

  /// The errors where the predicted tool passes each place of the ideal path: towards M C (ND)
  /// or towards C itself, and the tool axis' towards the ideal one (turned by M's rotation).
  [[nodiscard]] Errors errors_of(const Base& base) const {
    const std::vector<est::Deviation> dev = est::deviations(ideal_, *base.samples, base.target);
    const Eigen::Matrix3d rotation = base.target.rotation();
    return {ErrorProfile(ideal_.runs(), dev.size(),
                         [&](std::size_t i) {
                           if (!options_.invert_tracking) return std::pair{ideal_.position(dev[i].foot), dev[i].e};
                           // The whole tracking error instead: to where the original program's
                           // command was at that time (lag along the path included).
                           const Vec3& reference = reference_tips_[std::min(i, reference_tips_.size() - 1)];
                           return std::pair{ideal_.position(dev[i].foot), Vec3(reference - base.samples->actual[i])};
                         }),
            ErrorProfile(ideal_.runs(), turn_axis_ ? dev.size() : 0, [&](std::size_t i) {
              const est::Foot& f = dev[i].foot;
              return std::pair{ideal_.position(f),
                               Vec3(rotation * ideal_.axis(f.piece, f.u) - base.samples->actual_axis[i])};
            })};
  }

  /// Each free node by the error around it, averaged over +-smoothing_mm of path (a jagged
  /// correction of short blocks turns their junctions, the look-ahead slows down for it, and
  /// the changed timing changes the very errors it corrects).
  void step_nodes_against_the_error(const Errors& errors, bool first) {
    const double gain = policy_.gain();
    const std::vector<std::pair<double, double>> stretch = placement_.stretches(nodes_);
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
      Node& n = nodes_[k];
      if (n.pinned) {
        // Met exactly at rest: held on the ideal path itself (classic), or put where the best
        // placement M C of the path has it (ND: the form is free of where the whole path lies).
        // Not from the errors around it: they are those of the motions into and out of it.
        if (options_.objective == Objective::kNd) {
          n.correction = base_.target.apply(n.pose.tip) - n.pose.tip;
          if (turn_axis_) n.turn = base_.target.rotation() * n.pose.axis - n.pose.axis;
        }
        continue;
      }
      // The tool axis first: its turn moves the table, and with it the tool tip, so the tip's
      // first step waits for the turn's (S-path ND MAX after 8 iterations 0.0048 against 0.0122
      // mm), and the turn takes a share of the tip's gain (0.5: 0.0048 mm; 1: 0.0101 mm).
      if (!(turn_axis_ && first)) {
        n.correction += gain * errors.tip.smoothed(n.place, options_.smoothing_mm, stretch[k].first, stretch[k].second);
      }
      n.turn += options_.turn_gain * gain *
                errors.axis.smoothed(n.place, options_.smoothing_mm, stretch[k].first, stretch[k].second);
    }
  }

  /// The corrections themselves averaged alike (the pinned ones hold): what the step leaves
  /// uneven between short blocks would turn their junctions into corners.
  void smooth_corrections_along_the_path() {
    const std::vector<std::pair<double, double>> stretch = placement_.stretches(nodes_);
    const ErrorProfile field(ideal_.runs(), nodes_.size(), [&](std::size_t k) {
      return std::pair{nodes_[k].place, nodes_[k].correction};
    });
    const ErrorProfile turns(ideal_.runs(), nodes_.size(), [&](std::size_t k) {
      return std::pair{nodes_[k].place, nodes_[k].turn};
    });
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
      Node& n = nodes_[k];
      if (n.pinned) continue;
      n.correction = field.smoothed(n.place, options_.smoothing_mm, stretch[k].first, stretch[k].second);
      n.turn = turns.smoothed(n.place, options_.smoothing_mm, stretch[k].first, stretch[k].second);
    }
  }

  void bound_to_caps_and_axis_limits() {
    for (Node& n : nodes_) corrected_.bound(n);
  }

  Compensation finish(Termination why) {
    out_.stopped = why;
    out_.edit = corrected_.words(out_.toolpath, best_nodes_, placement_.writable());
    out_.points = static_cast<std::size_t>(
        std::count_if(best_nodes_.begin(), best_nodes_.end(), [](const Node& n) { return !n.pinned; }));
    if (out_.best == 0 && !out_.unchanged.empty()) out_.points = 0;
    if (out_.best == 0 && out_.iterations.size() > 1 && out_.unchanged.empty()) {
      // Why: the measure that held back the prediction the objective liked best.
      const Iteration& original = out_.iterations.front();
      std::size_t k = 1;
      for (std::size_t i = 2; i < out_.iterations.size(); ++i) {
        if (objective_of(options_.objective, out_.iterations[i], original) <
            objective_of(options_.objective, out_.iterations[k], original)) {
          k = i;
        }
      }
      const Iteration& it = out_.iterations[k];
      out_.unchanged = it.worse.empty() ? fmt::format("no correction lowered the objective (best: iteration {})", k)
                                        : fmt::format("every correction is worse in some measure (iteration {}: {})", k,
                                                      it.not_predicted.empty() ? it.worse : "not predicted");
      out_.points = 0;
    }
    return std::move(out_);
  }

  const nc::Program& program_;
  const nc::Toolpath& tp_;
  const kin::Machine& m_;
  const CompensateOptions& options_;
  const est::IdealPath& ideal_;
  const NodePlacement& placement_;
  const JunctionGuard& guard_;
  const CorrectedProgram corrected_;
  StepPolicy policy_;
  const bool turn_axis_;
  std::vector<Node> nodes_;       ///< the present corrections
  std::vector<Node> best_nodes_;  ///< those of the best prediction
  Base base_, best_;
  std::vector<Vec3> reference_tips_;  ///< invert_tracking: the original program's command tool tips, in time
  Compensation out_;
};

/// What both entry points read of a program first: its path and its programmed geometry.
struct Programmed {
  pred::Path path;
  pred::ProgrammedPath programmed;
};
Expected<Programmed> programmed_of(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                                   const CompensateOptions& options) {
  require_valid(options, "CompensateOptions");
  auto path = pred::build_path(program, tp, m);
  if (!path) return path.failure();
  Programmed out{std::move(*path), {}};
  out.programmed = pred::programmed_path(m, out.path);
  if (out.programmed.tips.empty()) return pred::no_feed_moves(program.file);
  return out;
}

}  // namespace

Expected<Compensation> compensate(const nc::Program& program, const nc::Toolpath& tp, const kin::Machine& m,
                                  const CompensateOptions& options) {
  const auto p = programmed_of(program, tp, m, options);
  if (!p) return p.failure();
  std::optional<est::IdealPath> own;
  if (!options.ideal) own.emplace(ideal_path(p->programmed));
  const est::IdealPath& ideal = options.ideal ? *options.ideal : *own;
  const NodePlacement placement(program, tp, m, p->path, p->programmed, ideal, options.ideal == nullptr);
  const auto guard = JunctionGuard::make(program, m, p->path, placement, options);
  if (!guard) return guard.failure();
  return Compensator(program, tp, m, options, ideal, placement, *guard).run();
}

Expected<Compensation> compensate_measured(const nc::Program& ran, const nc::Toolpath& tp, const kin::Machine& m,
                                           const est::IdealPath& ideal, const MeasuredRun& run,
                                           const CompensateOptions& options) {
  const auto p = programmed_of(ran, tp, m, options);
  if (!p) return p.failure();
  // No point inserted where the error bends by what the log's noise makes of it (1 um of noise
  // on the S-path's log at the 1 um tolerance: 402 blocks inserted in the first run, 2,100 by
  // the third, ND MAX worse from the second on): five deviations of the noise at least.
  CompensateOptions o = options;
  o.insert_tolerance_mm = o.insert_tolerance_mm > 0 ? std::max(o.insert_tolerance_mm, 5 * run.noise_mm) : 0.0;
  const NodePlacement placement(ran, tp, m, p->path, p->programmed, ideal, false);
  const auto guard = JunctionGuard::make(ran, m, p->path, placement, o);
  if (!guard) return guard.failure();
  return Compensator(ran, tp, m, o, ideal, placement, *guard).step_from_log(run);
}

int corrected_decimals(const nc::Toolpath& tp) {
  const bool inch =
      std::any_of(tp.moves.begin(), tp.moves.end(), [](const nc::Move& mv) { return (mv.flags & nc::kInch) != 0; });
  return inch ? 5 : 4;
}

std::string corrected_text(const nc::Program& program, const Compensation& c, std::vector<std::string> header) {
  emit::EmitOptions o;
  o.header = std::move(header);
  o.min_decimals = corrected_decimals(c.toolpath);
  return emit::emit(program, c.edit, o);
}

}  // namespace ndcomp::comp
