#include "ndcomp/predictor/identify.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "ndcomp/core/options.hpp"
#include "ndcomp/core/units.hpp"

namespace ndcomp::pred {
namespace {

constexpr int kStartIterations = 8;         // of each start's short fit
constexpr double kUnstableResidual = 1e12;  // um or urad (1000 km): no drive that follows at all

/// Residual units: um on linear axes, urad on rotary ones, so that one robust scale fits both.
double residual_scale(bool rotary) { return rotary ? 1e6 : 1e3; }

/// One axis' log and what is fitted: parameters as multiples of a scale each (their start
/// value, or a typical size where that is 0), so the solver sees numbers near 1.
struct AxisProblem {
  const std::vector<double>* command;
  const std::vector<double>* actual;
  /// The sample before the command first moves: the samples ahead of it are the drive at rest,
  /// which no parameter changes, so the fit leaves them out (an axis moving late in a long log
  /// would otherwise pay for simulating its standstill).
  std::size_t first = 0;
  kin::InterpolatorSettings settings;
  bool rotary = false;
  DriveParameters start;
  std::vector<std::string> keys;
  std::vector<double> scale;
  double static_ratio = 0;  // static / Coulomb friction at the start, kept while Coulomb is fitted

  [[nodiscard]] DriveParameters with(const double* x) const {
    DriveParameters p = start;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      set_parameter(p, keys[i], x[i] * scale[i], rotary);
      if (keys[i] == "coulomb_friction" && static_ratio > 0) {
        p.static_friction = p.coulomb_friction * static_ratio;
      }
    }
    return p;
  }

  [[nodiscard]] std::size_t size() const { return command->size() - first; }

  /// The drive run on the first `count` samples from `first` of the logged command; residuals =
  /// simulated - logged actual position.
  void residuals(const DriveParameters& p, double* r, std::size_t count) const {
    const double* c = command->data() + first;
    const double* a = actual->data() + first;
    AxisServo servo(p, settings, c[0], rotary);
    const double s = residual_scale(rotary);
    for (std::size_t j = 0; j < count; ++j) r[j] = (servo.follow(c[j]) - a[j]) * s;
  }
};

struct Residual {
  const AxisProblem* problem;
  std::size_t count;
  bool operator()(double const* const* x, double* r) const {
    problem->residuals(problem->with(x[0]), r, count);
    // A drive driven unstable by a trial step: tell the solver the step failed (before the
    // residuals overflow: their differences would make Ceres print the whole block).
    for (std::size_t j = 0; j < count; ++j) {
      if (!(std::fabs(r[j]) < kUnstableResidual)) return false;
    }
    return true;
  }
};

struct Solved {
  double cost = 0;
  int iterations = 0;
  bool converged = false;
  std::string termination;  ///< Ceres' message
};

/// Robust bounded least squares over the first `count` samples, from x (updated in place).
Solved solve(const AxisProblem& problem, std::size_t count, std::vector<double>& x, const std::vector<double>& lo,
             const std::vector<double>& hi, int max_iterations, double robust_scale) {
  const std::size_t p = x.size();
  auto* cost = new ceres::DynamicNumericDiffCostFunction<Residual, ceres::FORWARD>(new Residual{&problem, count});
  cost->AddParameterBlock(static_cast<int>(p));
  cost->SetNumResiduals(static_cast<int>(count));
  ceres::Problem solver_problem;
  solver_problem.AddResidualBlock(cost, new ceres::HuberLoss(robust_scale), x.data());
  for (std::size_t i = 0; i < p; ++i) {
    solver_problem.SetParameterLowerBound(x.data(), static_cast<int>(i), lo[i]);
    solver_problem.SetParameterUpperBound(x.data(), static_cast<int>(i), hi[i]);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.function_tolerance = 1e-10;
  so.parameter_tolerance = 1e-10;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &solver_problem, &summary);
  return {summary.final_cost, static_cast<int>(summary.iterations.size()),
          summary.termination_type == ceres::CONVERGENCE, summary.message};
}

/// Number of samples from `first` over which the command covers `share` of its whole travel.
std::size_t travel_share(const AxisProblem& problem, double share) {
  const std::vector<double>& c = *problem.command;
  double total = 0;
  for (std::size_t j = problem.first + 1; j < c.size(); ++j) total += std::fabs(c[j] - c[j - 1]);
  double sum = 0;
  for (std::size_t j = problem.first + 1; j < c.size(); ++j) {
    sum += std::fabs(c[j] - c[j - 1]);
    if (sum >= share * total) return j + 1 - problem.first;
  }
  return problem.size();
}

double rms(const std::vector<double>& r, double scale) {
  double sum = 0;
  for (double v : r) sum += v * v;
  return std::sqrt(sum / static_cast<double>(r.size())) / scale;
}

/// The fitted values' bounds and starting point, as multiples of their scales.
struct Bounds {
  std::vector<double> lo, hi, x0;
};
Bounds bounds_of(const AxisProblem& problem) {
  const std::size_t p = problem.keys.size();
  Bounds b{std::vector<double>(p), std::vector<double>(p), std::vector<double>(p)};
  for (std::size_t i = 0; i < p; ++i) {
    const ParameterRange range = *parameter_range(problem.keys[i], problem.rotary);
    b.lo[i] = range.lo / problem.scale[i];
    b.hi[i] = range.hi / problem.scale[i];
    b.x0[i] = get_parameter(problem.start, problem.keys[i], problem.rotary) / problem.scale[i];
  }
  return b;
}

/// The first part of the log the starts are tried on: a fifth of the axis' travel, at least 3000
/// samples (an axis that moves late in the log needs its motion in there).
std::size_t start_prefix(const AxisProblem& problem) {
  return std::max(travel_share(problem, 0.2), std::min<std::size_t>(problem.size(), 3000));
}

AxisFit fit_axis(const AxisProblem& problem, const IdentifyOptions& options, int axis) {
  const std::size_t n = problem.size(), p = problem.keys.size();
  const Bounds bounds = bounds_of(problem);
  const std::vector<double>&lo = bounds.lo, &hi = bounds.hi, &x0 = bounds.x0;
  std::vector<double> r(n);
  problem.residuals(problem.start, r.data(), n);
  AxisFit fit;
  fit.axis = axis;
  fit.rms_start = rms(r, residual_scale(problem.rotary));

  // Several starts, each a short fit on the log's first part; the best one is then fitted on
  // the whole log.
  std::vector<double> best = x0;
  const int starts = std::clamp(options.starts, 1, 5);
  if (starts > 1) {
    const std::size_t prefix = start_prefix(problem);
    double best_cost = std::numeric_limits<double>::infinity();
    static constexpr double kStartFactors[] = {1.0, 0.5, 2.0, 0.75, 1.5};
    for (int s = 0; s < starts; ++s) {
      std::vector<double> x(p);
      for (std::size_t i = 0; i < p; ++i) {
        const double v = x0[i] == 0 ? kStartFactors[s] : x0[i] * kStartFactors[s];
        x[i] = std::clamp(v, lo[i], hi[i]);
      }
      const Solved got = solve(problem, prefix, x, lo, hi, kStartIterations, options.robust_scale);
      if (got.cost < best_cost) {
        best_cost = got.cost;
        best = x;
      }
    }
  }
  // The whole log from the best start; should that end worse than the file's values (a start
  // good on the first part of the log may drive the axis unstable later: 0.11 -> 34 mm was
  // seen), from the file's values; and never a fit worse than them.
  auto finish = [&](std::vector<double>& x) {
    const Solved solved = solve(problem, n, x, lo, hi, options.max_iterations, options.robust_scale);
    fit.iterations = solved.iterations;
    fit.converged = solved.converged;
    fit.termination = solved.termination;
    problem.residuals(problem.with(x.data()), r.data(), n);
    return rms(r, residual_scale(problem.rotary));
  };
  fit.rms = finish(best);
  if (!(fit.rms <= fit.rms_start) && best != x0) {
    best = x0;
    fit.rms = finish(best);
  }
  if (!(fit.rms <= fit.rms_start)) {
    best = x0;
    fit.iterations = 0;
    fit.converged = false;
    fit.termination = "not fitted: every fit ended worse than the file's values, which are kept";
    problem.residuals(problem.start, r.data(), n);
    fit.rms = fit.rms_start;
  }
  fit.fitted = problem.with(best.data());  // r: its residuals, from finish or just above

  // Uncertainty from the Jacobian at the optimum: cov = s^2 (J^T J)^-1 with s^2 the residual
  // variance; directions of J^T J with eigenvalues below 1e-12 of the largest are not determined
  // by the log, and neither is any parameter with a share in them.
  std::vector<double> sigma(p, std::numeric_limits<double>::quiet_NaN());
  {
    Eigen::MatrixXd jac(n, p);
    std::vector<double> x = best, rp(n);
    for (std::size_t i = 0; i < p; ++i) {
      const double h = 1e-6 * std::max(1.0, std::fabs(x[i]));
      x[i] += h;
      problem.residuals(problem.with(x.data()), rp.data(), n);
      x[i] = best[i];
      for (std::size_t j = 0; j < n; ++j)
        jac(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(i)) = (rp[j] - r[j]) / h;
    }
    const Eigen::MatrixXd jtj = jac.transpose() * jac;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(jtj);
    const Eigen::VectorXd& lambda = eig.eigenvalues();
    const double floor = 1e-12 * lambda.maxCoeff();
    double ss = 0;
    for (double v : r) ss += v * v;
    const double variance = ss / static_cast<double>(std::max<std::size_t>(1, n - p));
    Eigen::MatrixXd inverse = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(p), static_cast<Eigen::Index>(p));
    std::vector<bool> determined(p, true);
    for (Eigen::Index e = 0; e < lambda.size(); ++e) {
      const Eigen::VectorXd v = eig.eigenvectors().col(e);
      if (lambda[e] > floor) {
        inverse += v * v.transpose() / lambda[e];
      } else {
        for (std::size_t i = 0; i < p; ++i) {
          if (std::fabs(v[static_cast<Eigen::Index>(i)]) > 1e-3) determined[i] = false;
        }
      }
    }
    for (std::size_t i = 0; i < p; ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      if (determined[i]) sigma[i] = std::sqrt(inverse(ii, ii) * variance) * problem.scale[i];
    }
  }
  for (std::size_t i = 0; i < p; ++i) {
    const double k = problem.rotary && problem.keys[i] == "backlash" ? units::kDegPerRad : 1.0;
    fit.values.push_back({problem.keys[i], get_parameter(problem.start, problem.keys[i], problem.rotary),
                          get_parameter(fit.fitted, problem.keys[i], problem.rotary), sigma[i] * k});
  }
  return fit;
}

constexpr double kTypicalIntegralTime = 0.01;  // s: the PI tried where the file's loop is P only
constexpr int kMaxDelayPeriods = 30;           // of the log: 30 ms at 1 ms

/// Schwarz's criterion of residuals of RMS `rms` [mm | rad] over n samples, k parameters.
double criterion(double rms, bool rotary, std::size_t n, int k) {
  const double r = rms * residual_scale(rotary);
  const auto samples = static_cast<double>(n);
  return samples * std::log(std::max(r * r, 1e-300)) + k * std::log(samples);
}

/// The delay in whole log periods whose short fit (from the file's values, on the first part of
/// the log) ends cheapest: every second period up to kMaxDelayPeriods, then the best one's
/// neighbours.
int fitted_delay(const AxisProblem& base, const IdentifyOptions& options) {
  const std::size_t prefix = start_prefix(base);
  auto cost = [&](int d) {
    AxisProblem q = base;
    q.start.delay = d * q.settings.period_s;
    auto [lo, hi, x] = bounds_of(q);
    return solve(q, prefix, x, lo, hi, kStartIterations, options.robust_scale).cost;
  };
  int best = 0;
  double best_cost = cost(0);
  for (int d = 2; d <= kMaxDelayPeriods; d += 2) {
    if (const double c = cost(d); c < best_cost) best_cost = c, best = d;
  }
  for (const int d : {best - 1, best + 1}) {
    if (d < 0) continue;
    if (const double c = cost(d); c < best_cost) best_cost = c, best = d;
  }
  return best;
}

/// Every DriveStructure fitted; the one of the least criterion returned, with the others.
AxisFit fit_structures(const AxisProblem& base, const IdentifyOptions& options, int axis) {
  std::vector<AxisFit> fits;
  std::vector<StructureFit> tried;
  for (const bool integral : {true, false}) {
    for (const bool delay : {false, true}) {
      AxisProblem q = base;
      q.start.integral_time =
          integral ? (base.start.integral_time > 0 ? base.start.integral_time : kTypicalIntegralTime) : 0;
      q.start.delay = delay ? fitted_delay(q, options) * q.settings.period_s : 0;
      fits.push_back(fit_axis(q, options, axis));
      const int k = static_cast<int>(q.keys.size()) + (integral ? 1 : 0) + (delay ? 1 : 0);
      tried.push_back({{integral, delay},
                       fits.back().rms,
                       k,
                       q.start.delay,
                       criterion(fits.back().rms, base.rotary, base.size(), k)});
    }
  }
  std::size_t chosen = 0;
  for (std::size_t i = 1; i < tried.size(); ++i) {
    if (tried[i].criterion < tried[chosen].criterion) chosen = i;
  }
  AxisFit out = std::move(fits[chosen]);
  std::vector<double> r(base.size());
  base.residuals(base.start, r.data(), r.size());
  out.rms_start = rms(r, residual_scale(base.rotary));  // of the file's own structure
  out.structures = std::move(tried);
  out.chosen = chosen;
  return out;
}

/// Offset of a 1-based (line, column) in a text.
std::size_t offset_of(const std::string& text, SourceLocation at) {
  std::size_t offset = 0;
  for (std::uint32_t line = 1; line < at.line && offset < text.size(); ++line) {
    const std::size_t nl = text.find('\n', offset);
    if (nl == std::string::npos) return text.size();
    offset = nl + 1;
  }
  return std::min(text.size(), offset + at.column - 1);
}

/// A TOML basic string of `s`.
std::string toml_string(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      out += fmt::format("\\u{:04x}", static_cast<unsigned char>(c));
      continue;
    }
    out += c;
  }
  return out + '"';
}

}  // namespace

std::string DriveStructure::name() const { return fmt::format("{}{}", integral ? "PI" : "P", delay ? " + delay" : ""); }

const std::vector<std::string_view>& default_fit_keys() {
  static const std::vector<std::string_view> keys{"position_gain", "velocity_feedforward", "load_mass", "load_inertia",
                                                  "coulomb_friction"};
  return keys;
}

Expected<Identification> identify(const kin::Machine& m, const kin::Trace& log, const IdentifyOptions& options) {
  require_valid(options, "IdentifyOptions");
  std::vector<std::string_view> keys(options.keys.begin(), options.keys.end());
  if (keys.empty()) keys = default_fit_keys();
  for (const std::string_view key : keys) {
    if (std::find(servo_keys().begin(), servo_keys().end(), key) == servo_keys().end()) {
      return Error{fmt::format("error: '{}' is not a servo parameter", key)};
    }
    if (!parameter_range(key, false) && !parameter_range(key, true)) {
      return Error{fmt::format("error: '{}' is a setting of the machine, not fitted", key)};
    }
  }
  Identification id;
  id.samples = log.size();
  id.log_file = log.file;
  if (log.size() < 2) return Error::at(log.file, {}, "the log has fewer than two samples");
  id.log_duration_s = log.t.back() - log.t.front();
  const double dt = id.log_duration_s / static_cast<double>(log.size() - 1);
  for (std::size_t i = 1; i < log.size(); ++i) {
    const double step = log.t[i] - log.t[i - 1];
    if (std::fabs(step - dt) > 1e-3 * dt + 1e-7) {
      return Error::at(log.file, {log.rows[i], 0},
                       fmt::format("time step {} s; the log must be sampled at a constant "
                                   "period ({} s on average)",
                                   step, dt));
    }
  }
  kin::InterpolatorSettings settings = m.interpolator;
  settings.period_s = dt;
  const double ratio = dt / settings.servo_period_s;
  if (ratio < 1 - 1e-6 || std::fabs(ratio - std::round(ratio)) > 1e-3) {
    return Error::at(log.file, {},
                     fmt::format("the log's period {} s is not a whole multiple of the servo "
                                 "period {} s of machine {}",
                                 dt, settings.servo_period_s, m.name));
  }
  std::vector<AxisProblem> problems;
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (!m.has_axis[k] || log.command[k].empty() || log.actual[k].empty()) continue;
    auto start = drive_parameters(m, k);
    if (!start) return start.failure();
    if (!*start) continue;  // an ideal axis has nothing to fit
    const std::vector<double>& c = log.command[k];
    const auto moves = std::find_if(c.begin(), c.end(), [&](double v) { return v != c.front(); });
    const auto first = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, moves - c.begin() - 1));
    AxisProblem a{&c, &log.actual[k], first, settings, kin::is_rotary(k), **start, {}, {}, 0};
    for (const std::string_view key : keys) {
      const auto range = parameter_range(key, a.rotary);
      if (!range) continue;  // e.g. load_mass on a rotary axis
      const double v = get_parameter(a.start, key, a.rotary);
      a.keys.emplace_back(key);
      a.scale.push_back(v != 0 ? std::fabs(v) : range->typical);
    }
    if (a.start.coulomb_friction > 0) a.static_ratio = a.start.static_friction / a.start.coulomb_friction;
    // Too little motion to learn from: the command must move well beyond the noise.
    const auto [lo, hi] = std::minmax_element(a.command->begin(), a.command->end());
    const double travel = (*hi - *lo) * residual_scale(a.rotary);
    if (travel < 100 * options.robust_scale) {
      id.notes.push_back(fmt::format(
          "axis {} moves only {:.4g} {} in the log: not fitted "
          "(identification needs motion well beyond the noise)",
          kin::kAxisLetters[k], (*hi - *lo) * (a.rotary ? units::kDegPerRad : 1.0), a.rotary ? "deg" : "mm"));
      continue;
    }
    if (a.keys.empty()) continue;
    problems.push_back(std::move(a));
    AxisFit fit;
    fit.axis = k;
    id.axes.push_back(std::move(fit));
  }
  if (problems.empty()) {
    std::string why;
    for (const std::string& note : id.notes) why += "; " + note;
    return Error::at(log.file, {},
                     fmt::format("no axis to identify: the log needs <AXIS>_cmd and <AXIS>_act "
                                 "columns of moving axes that have a servo table in machine {}{}",
                                 m.name, why));
  }
  std::mutex progress_lock;  // the axes finish on worker threads
  std::size_t done = 0;
  if (options.progress) options.progress(0, problems.size());
  tbb::parallel_for(std::size_t{0}, problems.size(), [&](std::size_t i) {
    id.axes[i] = options.choose_structure ? fit_structures(problems[i], options, id.axes[i].axis)
                                          : fit_axis(problems[i], options, id.axes[i].axis);
    if (options.progress) {
      const std::lock_guard<std::mutex> hold(progress_lock);
      options.progress(++done, problems.size());
    }
  });
  return id;
}

std::string updated_machine_text(const std::string& text, const kin::Machine& m, const Identification& id) {
  struct Edit {
    std::size_t begin, end;
    std::string replacement;
  };
  std::vector<Edit> edits;
  if (m.name_end.line > 0) {
    const std::string base = m.name.substr(0, m.name.find(" identified from "));
    edits.push_back({offset_of(text, m.name_begin), offset_of(text, m.name_end),
                     toml_string(fmt::format("{} identified from {}", base, id.log_file))});
  }
  for (const AxisFit& fit : id.axes) {
    const kin::ServoTable& table = m.servo[fit.axis];
    const bool rotary = kin::is_rotary(fit.axis);
    std::vector<std::pair<std::string_view, double>> writes;
    for (const FittedValue& v : fit.values) {
      writes.emplace_back(v.key, v.value);
      if (v.key == "coulomb_friction" && table.find("static_friction")) {
        writes.emplace_back("static_friction", get_parameter(fit.fitted, "static_friction", rotary));
      }
    }
    if (!fit.structures.empty()) {  // the chosen structure's, where it is not the file's
      const auto file = drive_parameters(m, fit.axis);
      for (const std::string_view key : {"integral_time", "delay"}) {
        const double value = get_parameter(fit.fitted, key, rotary);
        if (file && *file && value != get_parameter(**file, key, rotary)) writes.emplace_back(key, value);
      }
    }
    for (const auto& [key, value] : writes) {
      const std::string number = fmt::format("{:.6g}", value);
      if (const kin::ServoValue* sv = table.find(key)) {
        edits.push_back({offset_of(text, sv->begin), offset_of(text, sv->end), number});
      } else {  // a new line after the table's last value
        const std::size_t at = text.find('\n', offset_of(text, table.values.back().end));
        const std::size_t pos = at == std::string::npos ? text.size() : at + 1;
        edits.push_back({pos, pos, fmt::format("{}{} = {}\n", at == std::string::npos ? "\n" : "", key, number)});
      }
    }
  }
  std::stable_sort(edits.begin(), edits.end(), [](const Edit& a, const Edit& b) { return a.begin > b.begin; });
  std::string out = text;
  for (const Edit& e : edits) out.replace(e.begin, e.end - e.begin, e.replacement);
  return out;
}

std::optional<std::string> IdentifyOptions::invalid() const {
  if (starts < 1 || starts > 5)
    return out_of_range("starts", starts, "in [1, 5] (the file's values and four scalings)");
  if (max_iterations < 1) return out_of_range("max_iterations", max_iterations, ">= 1");
  if (!(robust_scale > 0)) return out_of_range("robust_scale", robust_scale, "> 0");
  return std::nullopt;
}

}  // namespace ndcomp::pred
