// Compensation of the shipped test pieces on the shipped machine, judged as a user would: the
// corrected program re-parsed, predicted and measured against the ORIGINAL program's path.
#include "ndcomp/compensator/compensate.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <regex>
#include <sstream>

#include "ndcomp/estimator/estimate.hpp"
#include "ndcomp/predictor/path.hpp"
#include "ndcomp/predictor/simulate.hpp"
#include "test_support.hpp"

namespace ndcomp::comp {
namespace {

/// ND MAX and RMS of `text` predicted on m, against the ideal path of `original`.
std::pair<double, double> nd_of(const std::string& text, const test::Resolved& original, const kin::Machine& m) {
  const test::Resolved r = test::run(text);
  EXPECT_TRUE(r.ok()) << r.messages();
  const auto path = pred::build_path(original.parsed.program, original.tp(), m);
  const pred::ProgrammedPath programmed = pred::programmed_path(m, *path);
  const est::IdealPath ideal(programmed.tips, programmed.axes, {}, programmed.breaks);
  est::ToolSamples s;
  const auto summary = pred::simulate(r.parsed.program, r.tp(), m, [&](const kin::TraceSample& t) {
    if (!t.rapid) s.add(t);
  });
  EXPECT_TRUE(summary);
  est::EstimateOptions o;
  o.final_only = true;
  const est::Estimate e = est::estimate(ideal, s, o);
  const est::ErrorStats st = est::error_stats(e.samples);
  return {st.nd.max, st.nd.rms};
}

/// The default machine with each servo gain, feed-forward, inertia and friction value scaled by
/// its own factor 1 + spread u, u uniform in [-1, 1] (a held-out machine unlike the model).
kin::Machine perturbed(double spread, std::uint64_t seed) {
  std::string text;
  for (const auto& [name, t] : kin::builtin_machines()) {
    if (name == kin::kDefaultMachine) text = t;
  }
  std::mt19937_64 rng(seed);
  static const std::regex value(
      "^((position_gain|velocity_feedforward|acceleration_feedforward|velocity_gain|motor_inertia|load_mass|"
      "load_inertia|viscous_friction|coulomb_friction|static_friction) = )([0-9.eE+-]+)",
      std::regex::multiline);
  std::string out;
  auto at = text.cbegin();
  double coulomb = 1;  // the static friction keeps its ratio to the Coulomb friction before it
  for (std::sregex_iterator it(text.begin(), text.end(), value), end; it != end; ++it) {
    const double u = 2 * (static_cast<double>(rng() >> 11) * 0x1.0p-53) - 1;
    const double factor = (*it)[2] == "static_friction" ? coulomb : 1 + spread * u;
    if ((*it)[2] == "coulomb_friction") coulomb = factor;
    out.append(at, (*it)[0].first).append((*it)[1].str()).append(fmt::format("{:.6g}", std::stod((*it)[3].str()) * factor));
    at = (*it)[0].second;
  }
  out.append(at, text.cend());
  auto r = kin::parse_machine("perturbed.toml", out);
  EXPECT_TRUE(r.machine) << r.diagnostics[0].format();
  return *r.machine;
}

TEST(Compensate, ShippedPiecesOnTheShippedMachine) {
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  for (const char* name : {"s-path", "butterfly"}) {
    const std::string text =
        test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / (std::string(name) + ".nc"));
    const test::Resolved original = test::run(text);
    ASSERT_TRUE(original.ok()) << original.messages();
    const auto c = compensate(original.parsed.program, original.tp(), m);  // 8 iterations
    ASSERT_TRUE(c) << c.error();
    for (std::size_t k = 0; k < c->iterations.size(); ++k) {
      const Iteration& i = c->iterations[k];
      fmt::print("[ compens. ] {} iteration {}: ND MAX {:.5f} RMS {:.5f} mm, classical MAX {:.5f} mm, "
                 "form {:.5f} mm, orientation MAX {:.3f} deg, largest correction {:.4f} mm\n",
                 name, k, i.nd_max, i.nd_rms, i.classic_max, i.form_error_mm, i.orientation_max_rad * 57.29578,
                 i.largest_correction_mm);
    }
    const std::string corrected = emit::emit(original.parsed.program, c->edit);
    const auto [before_max, before_rms] = nd_of(text, original, m);
    const auto [after_max, after_rms] = nd_of(corrected, original, m);
    fmt::print("[ compens. ] {}: {} points; ND MAX {:.5f} -> {:.5f} mm ({:.1f} % cut), RMS {:.5f} -> {:.5f} mm "
               "({:.1f} % cut)\n",
               name, c->points, before_max, after_max, 100 * (1 - after_max / before_max), before_rms, after_rms,
               100 * (1 - after_rms / before_rms));
    // The figures compensate reported for its best iteration are the corrected program's.
    // (The emitted words are rounded to the program's decimals: a little may change.)
    EXPECT_NEAR(after_max, c->iterations[c->best].nd_max, 0.02 * after_max) << name;
    // The acceptance: ND MAX and RMS cut by 95 % or more (measured: S-path 97.6 % and
    // 98.4 %, butterfly 96.0 % and 97.2 %), the classical error cut, the orientation error not
    // worse (measured: cut by 98 % and 80 %), the form error cut by 90 % or more.
    EXPECT_LT(after_max, 0.05 * before_max) << name;
    EXPECT_LT(after_rms, 0.05 * before_rms) << name;
    const Iteration& best = c->iterations[c->best];
    EXPECT_LT(best.classic_max, c->iterations[0].classic_max) << name;
    EXPECT_LT(best.orientation_max_rad, c->iterations[0].orientation_max_rad) << name;
    EXPECT_LT(best.form_error_mm, 0.1 * c->iterations[0].form_error_mm) << name;
    // Held-out machines up to +-2 % off the model: still cut by half or more, never worse
    // (bench/robustness.py gives the table for more machines and larger spreads).
    for (const std::uint64_t seed : {11u, 12u}) {
      const kin::Machine held_out = perturbed(0.02, seed);
      const auto [b_max, b_rms] = nd_of(text, original, held_out);
      const auto [a_max, a_rms] = nd_of(corrected, original, held_out);
      fmt::print("[ compens. ] {} on a machine +-2 % off (seed {}): ND MAX {:.5f} -> {:.5f}, RMS {:.5f} -> {:.5f} mm\n",
                 name, seed, b_max, a_max, b_rms, a_rms);
      EXPECT_LT(a_max, 0.5 * b_max) << name << " seed " << seed;
      EXPECT_LT(a_rms, 0.5 * b_rms) << name << " seed " << seed;
    }
  }
}

/// The number after `letter` in an NC line (NaN when absent).
double word(const std::string& line, char letter) {
  const std::size_t at = line.find(letter);
  return at == std::string::npos ? std::nan("") : std::stod(line.substr(at + 1));
}

TEST(Compensate, InsertedBlocksKeepTheTimeAndStopsStayWhereTheyAre) {
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const std::string text = test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / "s-path.nc");
  const test::Resolved original = test::run(text);
  ASSERT_TRUE(original.ok()) << original.messages();
  CompensateOptions options;
  options.objective = Objective::kClassic;
  options.iterations = 2;
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  ASSERT_GT(c->iterations[c->best].inserted, 0u);
  const std::string corrected = emit::emit(original.parsed.program, c->edit);
  std::vector<std::string> a, b;
  for (auto* v : {&a, &b}) {
    std::istringstream in(v == &a ? text : corrected);
    for (std::string line; std::getline(in, line);) v->push_back(line);
  }
  // Under G93 a block split in two takes the time it took: 1/F of the parts add up.
  double inserted_time = 0;
  std::size_t k = 0, split = 0;
  for (const std::string& line : b) {
    if (line.find(emit::kInsertMarker) != std::string::npos) {
      inserted_time += 1 / word(line, 'F');
      continue;
    }
    ASSERT_LT(k, a.size());
    if (inserted_time > 0) {
      EXPECT_NEAR(inserted_time + 1 / word(line, 'F'), 1 / word(a[k], 'F'), 1e-6 / word(a[k], 'F')) << line;
      ++split;
    }
    inserted_time = 0;
    // The stops (the rapid's end, the plunge's and the contour's last point) are met at rest:
    // classic leaves them on the programmed path.
    if (a[k].find("G00") != std::string::npos || a[k].find("G94") != std::string::npos ||
        (k + 1 < a.size() && a[k + 1].find("G94") != std::string::npos) || (k + 1 < a.size() && a[k + 1] == "G93")) {
      for (const char axis : {'X', 'Y', 'Z', 'A', 'B'}) {
        const double x = word(line, axis), y = word(a[k], axis);
        EXPECT_TRUE(x == y || (std::isnan(x) && std::isnan(y))) << line;
      }
    }
    ++k;
  }
  EXPECT_EQ(k, a.size());
  EXPECT_GT(split, 0u);
}

}  // namespace
}  // namespace ndcomp::comp
