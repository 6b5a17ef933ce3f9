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

#include "machine_logs.hpp"
#include "ndcomp/compensator/measured.hpp"
#include "ndcomp/estimator/estimate.hpp"
#include "ndcomp/predictor/identify.hpp"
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
    out.append(at, (*it)[0].first)
        .append((*it)[1].str())
        .append(fmt::format("{:.6g}", std::stod((*it)[3].str()) * factor));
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
      fmt::print(
          "[ compens. ] {} iteration {}: ND MAX {:.5f} RMS {:.5f} mm, classical MAX {:.5f} mm, "
          "form {:.5f} mm, orientation MAX {:.3f} deg, largest correction {:.4f} mm\n",
          name, k, i.nd_max, i.nd_rms, i.classic_max, i.form_error_mm, i.orientation_max_rad * 57.29578,
          i.largest_correction_mm);
    }
    const std::string corrected = corrected_text(original.parsed.program, *c);
    const auto [before_max, before_rms] = nd_of(text, original, m);
    const auto [after_max, after_rms] = nd_of(corrected, original, m);
    fmt::print(
        "[ compens. ] {}: {} points; ND MAX {:.5f} -> {:.5f} mm ({:.1f} % cut), RMS {:.5f} -> {:.5f} mm "
        "({:.1f} % cut)\n",
        name, c->points, before_max, after_max, 100 * (1 - after_max / before_max), before_rms, after_rms,
        100 * (1 - after_rms / before_rms));
    // The figures compensate reported for its best iteration are the corrected program's.
    // (The emitted words are rounded to the program's decimals: a little may change.)
    EXPECT_NEAR(after_max, c->iterations[c->best].nd_max, 0.02 * after_max) << name;
    // The issue's acceptance: ND MAX and RMS cut by 95 % or more (measured: S-path 97.6 % and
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

TEST(Compensate, EndToEndFromALogOfTheMachine) {
  // The real path: a machine whose servo values are up to +-15 % off the shipped ones, a log
  // of it on an identification program with 1 um of noise, identify from the log, compensate
  // the S-path with the identified machine, and predict both programs on the true machine.
  const kin::Machine start = *kin::load_machine("ab-table").machine;
  const kin::Machine truth = perturbed(0.15, 13);
  std::vector<kin::TraceSample> samples;
  const test::Resolved excitation = test::run(test::excitation(0));
  ASSERT_TRUE(excitation.ok()) << excitation.messages();
  ASSERT_TRUE(pred::simulate(excitation.parsed.program, excitation.tp(), truth,
                             [&](const kin::TraceSample& x) { samples.push_back(x); }));
  const auto id = pred::identify(start, test::noisy_log(samples, 5));
  ASSERT_TRUE(id) << id.error();
  std::string text;
  for (const auto& [name, t] : kin::builtin_machines()) {
    if (name == kin::kDefaultMachine) text = t;
  }
  const auto identified = kin::parse_machine("identified.toml", pred::updated_machine_text(text, start, *id));
  ASSERT_TRUE(identified.machine) << identified.diagnostics[0].format();

  const std::string s_path = test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / "s-path.nc");
  const test::Resolved original = test::run(s_path);
  ASSERT_TRUE(original.ok()) << original.messages();
  const auto c = compensate(original.parsed.program, original.tp(), *identified.machine);
  ASSERT_TRUE(c) << c.error();
  const auto [before_max, before_rms] = nd_of(s_path, original, truth);
  const auto [after_max, after_rms] = nd_of(corrected_text(original.parsed.program, *c), original, truth);
  fmt::print(
      "[ compens. ] end to end on the true machine: ND MAX {:.5f} -> {:.5f} mm ({:.1f} % cut), RMS {:.5f} -> "
      "{:.5f} mm ({:.1f} % cut)\n",
      before_max, after_max, 100 * (1 - after_max / before_max), before_rms, after_rms,
      100 * (1 - after_rms / before_rms));
  // Issue 8's acceptance for the real path was 95 % under the ND objective (bench/end_to_end.py:
  // 96.8-97.9 % on 10 cases), which leaves the part displaced; the default objective, which
  // corrects where the part lies too, cuts 93.9 % of ND MAX and 93.6 % of RMS here (measured
  // 2026-12-17).
  EXPECT_LT(after_max, 0.1 * before_max);
  EXPECT_LT(after_rms, 0.1 * before_rms);
}

/// A shipped example's text, parsed and resolved.
struct Example {
  std::string text;
  test::Resolved original;
};
Example example(const char* name) {
  Example e{test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / (std::string(name) + ".nc")), {}};
  e.original = test::run(e.text);
  return e;
}

/// The number after `letter` in an NC line (NaN when absent).
double word(const std::string& line, char letter) {
  const std::size_t at = line.find(letter);
  return at == std::string::npos ? std::nan("") : std::stod(line.substr(at + 1));
}

TEST(Compensate, OneStepFromTheLogOfAMachineUnlikeTheModel) {
  // The machine: the ab-table with velocity feed-forward 0.3 on its rotary axes, which the
  // model lacks. Its log of the S-path (the simulator's trace of it, every column) against the
  // model's ideal path; one step on the model; the written program run on the machine and
  // measured against the original's path by the estimator.
  const kin::Machine model = *kin::load_machine("ab-table").machine;
  std::string text;
  for (const auto& [name, t] : kin::builtin_machines()) {
    if (name == kin::kDefaultMachine) text = t;
  }
  std::size_t at = 0;
  for (const char* axis : {"[axes.A.servo]", "[axes.B.servo]"}) {
    at = text.find("velocity_feedforward = 0.0", text.find(axis));
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 26, "velocity_feedforward = 0.3");
  }
  const auto parsed = kin::parse_machine("rotary-ff.toml", text);
  ASSERT_TRUE(parsed.machine) << (parsed.diagnostics.empty() ? "" : parsed.diagnostics.front().format());
  const kin::Machine& plant = *parsed.machine;
  const auto [source, original] = example("s-path");
  ASSERT_TRUE(original.ok()) << original.messages();
  kin::TraceWriter log(plant);
  ASSERT_TRUE(
      pred::simulate(original.parsed.program, original.tp(), plant, [&](const kin::TraceSample& s) { log.add(s); }));
  const auto trace = kin::read_trace("log.csv", log.text(), {});
  ASSERT_TRUE(trace) << trace.error();
  const auto run = measured_run(*trace, model, original.parsed.program, original.tp());
  ASSERT_TRUE(run) << run.error();
  const auto ideal = ideal_path(original.parsed.program, original.tp(), model);
  ASSERT_TRUE(ideal) << ideal.error();
  const auto c = compensate_measured(original.parsed.program, original.tp(), model, *ideal, *run);
  ASSERT_TRUE(c) << c.error();
  ASSERT_EQ(c->iterations.size(), 2u);
  EXPECT_EQ(c->best, 1u);
  const auto [before, before_rms] = nd_of(source, original, plant);
  EXPECT_NEAR(c->iterations[0].nd_max, before, 1e-6);  // the log's figures are the machine's
  const auto [after, after_rms] = nd_of(corrected_text(original.parsed.program, *c), original, plant);
  // On the machine, not the model: ND MAX 0.1292 -> 0.0076 mm (94.1 %), RMS 0.0755 -> 0.0036
  // mm; the model predicts 0.0718 mm for it (measured 2026-12-18).
  EXPECT_LT(after, 0.1 * before);
  EXPECT_LT(after_rms, 0.1 * before_rms);
  // The model's prediction of the written program is its own, not the machine's.
  EXPECT_GT(std::fabs(c->iterations[1].nd_max - after), 1e-4);
}

TEST(Compensate, InsertedBlocksKeepTheTimeAndStopsStayWhereTheyAre) {
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const auto [text, original] = example("s-path");
  ASSERT_TRUE(original.ok()) << original.messages();
  CompensateOptions options;
  options.objective = Objective::kClassic;
  options.max_iterations = 2;
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  ASSERT_GT(c->iterations[c->best].inserted, 0u);
  const std::string corrected = corrected_text(original.parsed.program, *c);
  std::vector<std::string> a, b;
  for (auto* v : {&a, &b}) {
    std::istringstream in(v == &a ? text : corrected);
    for (std::string line; std::getline(in, line);) v->push_back(line);
  }
  // Under G93 a block split in two takes the time it took: 1/F of the parts add up. (Under
  // G94, the plunge and the retract, the parts keep the feed.)
  double inserted_time = 0;
  std::size_t k = 0, split = 0;
  bool inverse_time = false;
  for (const std::string& line : b) {
    if (line.find(emit::kInsertMarker) != std::string::npos) {
      inserted_time += 1 / word(line, 'F');
      continue;
    }
    ASSERT_LT(k, a.size());
    if (a[k] == "G93") inverse_time = true;
    if (a[k].find("G94") != std::string::npos) inverse_time = false;
    if (!inverse_time && inserted_time > 0) {
      EXPECT_EQ(word(a[k], 'F'), word(line, 'F')) << line;
      inserted_time = 0;
    }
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

namespace ndcomp::comp {
namespace {

/// Lines of a text.
std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

TEST(Compensate, InsertedBlocksOnlyMove) {
  // An inserted point is written as a copy of its block: where the block does more than move
  // (coolant on with the plunge, a spindle speed with the retract) it is not split, so that
  // nothing but the motion is done twice.
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  std::vector<std::string> lines =
      lines_of(test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / "s-path.nc"));
  std::size_t plunge = 0, retract = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].rfind("G01", 0) == 0 && !plunge) plunge = i;
    if (lines[i].rfind("G94 G01", 0) == 0) retract = i;
  }
  ASSERT_GT(plunge, 0u);
  ASSERT_GT(retract, plunge);
  std::string text;
  for (std::size_t i = 0; i < lines.size(); ++i)
    text += lines[i] + (i == plunge ? " M08" : i == retract ? " S1000" : "") + "\n";
  const test::Resolved original = test::run(text);
  ASSERT_TRUE(original.ok()) << original.messages();
  CompensateOptions options;
  options.max_iterations = 3;
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  ASSERT_GT(c->iterations[c->best].inserted, 0u);
  std::size_t coolant = 0, speed = 0;
  for (const std::string& line : lines_of(corrected_text(original.parsed.program, *c))) {
    coolant += line.find("M08") != std::string::npos;
    speed += line.find("S1000") != std::string::npos;
    if (line.find(emit::kInsertMarker) == std::string::npos) continue;
    const std::string words = line.substr(0, line.find('('));
    EXPECT_EQ(words.find_first_not_of("GXYZABF0123456789.- "), std::string::npos) << line;
  }
  EXPECT_EQ(coolant, 1u);
  EXPECT_EQ(speed, 1u);
}

TEST(Compensate, CorrectionsStayWithinTheAxisLimits) {
  // A 360-gon of radius 20 mm, started at its leftmost vertex, whose rightmost vertex (halfway,
  // a free point) is at X = 300 mm, the ab-table's X limit: the servo lag cuts inside the
  // curve, so the correction pushes outwards, beyond the limit there.
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  std::string text = "G21 G90 G94 G17\nG00 X260 Y0 Z-100 A0 B0\n";
  for (int i = 1; i <= 360; ++i) {
    const double a = M_PI + 2 * M_PI * i / 360;
    text += fmt::format("G01 X{:.4f} Y{:.4f} F6000\n", std::min(300.0, 280 + 20 * std::cos(a)), 20 * std::sin(a));
  }
  text += "M30\n";
  const test::Resolved original = test::run(text);
  ASSERT_TRUE(original.ok()) << original.messages();
  const auto c = compensate(original.parsed.program, original.tp(), m);
  ASSERT_TRUE(c) << c.error();
  const Iteration& best = c->iterations[c->best];
  EXPECT_GT(best.at_limit, 0u);                           // held back, and said so
  EXPECT_LT(best.nd_max, 0.7 * c->iterations[0].nd_max);  // measured: 7.8 -> 4.8 um, 3 points held
  for (const nc::Move& mv : c->toolpath.moves) EXPECT_LE(mv.end[nc::kX], 300 + 1e-9);
  // The written program, too (its words rounded as the program's), and it is not refused.
  const test::Resolved again = test::run(corrected_text(original.parsed.program, *c));
  ASSERT_TRUE(again.ok()) << again.messages();
  for (const nc::Move& mv : again.tp().moves) EXPECT_LE(mv.end[nc::kX], 300 + 1e-9);
  EXPECT_TRUE(pred::build_path(again.parsed.program, again.tp(), m));
}

TEST(Compensate, CappedCorrectionsChangeOnlyCoordinatesAndWithinTheCap) {
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const std::string text = test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / "s-path.nc");
  const test::Resolved original = test::run(text);
  ASSERT_TRUE(original.ok()) << original.messages();
  for (const bool tip_only : {true, false}) {
    CompensateOptions options;
    options.cap_mm = 0.05;  // below the 0.2 mm the S-path needs
    options.cap_rad = 0.1 * M_PI / 180;
    options.correct_orientation = !tip_only;
    options.max_iterations = 2;
    options.insert_tolerance_mm = 0;  // block for block, to compare them
    // Capped this far the correction cuts the classical error but not the ND error (0.1992 ->
    // 0.2011 mm), which the default would not write: the caps are what is tested here.
    options.objective = Objective::kClassic;
    options.never_worse = {1e9, 1e9, 1e9};
    const auto c = compensate(original.parsed.program, original.tp(), m, options);
    ASSERT_TRUE(c) << c.error();
    EXPECT_GT(c->iterations[c->best].capped, 0u);
    const std::string corrected = corrected_text(original.parsed.program, *c);
    const test::Resolved again = test::run(corrected);
    ASSERT_TRUE(again.ok()) << again.messages();
    ASSERT_EQ(again.tp().moves.size(), original.tp().moves.size());
    double largest = 0, largest_turn = 0;
    for (std::size_t i = 0; i < original.tp().moves.size(); ++i) {
      const nc::Move &a = original.tp().moves[i], &b = again.tp().moves[i];
      kin::JointVector qa = kin::JointVector::Zero(), qb = qa;
      for (int k = 0; k < kin::kAxisCount; ++k) qa[k] = a.end[k], qb[k] = b.end[k];
      // The tool tip in the workpiece, and its axis.
      largest = std::max(largest, (kin::forward(m, qb).tip - kin::forward(m, qa).tip).norm());
      largest_turn = std::max(largest_turn, est::angle_between(kin::forward(m, qa).axis, kin::forward(m, qb).axis));
      if (tip_only) {
        EXPECT_EQ(qa.tail<3>(), qb.tail<3>()) << "block " << i;
      }
      EXPECT_EQ(a.feed, b.feed) << "block " << i;
    }
    EXPECT_LE(largest, 0.05 + 1e-6) << tip_only;  // the words' 7 decimals
    EXPECT_LE(largest_turn, 0.1 * M_PI / 180 + 1e-6) << tip_only;
    EXPECT_GT(largest, 0.04) << tip_only;
    // Every line but the header and the coordinates as it was.
    const auto la = lines_of(text), lb = lines_of(corrected);
    ASSERT_EQ(lb.size(), la.size());
    const std::regex coordinates("[XYZAB]-?[0-9.]+");
    for (std::size_t i = 0; i < la.size(); ++i) {
      EXPECT_EQ(std::regex_replace(la[i], coordinates, "#"), std::regex_replace(lb[i], coordinates, "#")) << i;
    }
  }
}

TEST(Compensate, SharpCornersAreStopsAndStayWhereTheyAre) {
  // A square with bowed sides (2 mm sagitta, 12 points a side) at F6000: each corner turns by
  // more than the interpolator's corner angle, so the machine stops there and meets it at rest;
  // classic keeps the corners on the programmed path and corrects the sides between them.
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  std::string text = "G21 G90 G94 G17\nG00 X0 Y0 Z-100 A10 B10\n";
  const Eigen::Vector2d corner[] = {{0, 0}, {20, 0}, {20, 20}, {0, 20}, {0, 0}};
  for (int side = 0; side < 4; ++side) {
    const Eigen::Vector2d d = corner[side + 1] - corner[side], outward(d.y() / 20, -d.x() / 20);
    for (int i = 1; i <= 12; ++i) {
      const double u = i / 12.0;
      const Eigen::Vector2d p = corner[side] + u * d + 8 * u * (1 - u) * outward;
      text += fmt::format("G01 X{:.4f} Y{:.4f} F6000\n", p.x(), p.y());
    }
  }
  text += "M30\n";
  const test::Resolved original = test::run(text);
  ASSERT_TRUE(original.ok()) << original.messages();
  CompensateOptions options;
  options.objective = Objective::kClassic;
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  // The sides are the 12 lines programmed, whose every vertex the interpolator blends at
  // F6000: correcting the blends needs points nearer the vertices than the 0.1 mm a block takes
  // in the machine's 1 ms block time there, so they stay (measured: classical MAX 3.87 -> 3.85
  // um; with inserted blocks of 0.2 ms before the block time, 3.31 um). Never worse.
  EXPECT_LE(c->iterations[c->best].classic_max, c->iterations[0].classic_max);
  EXPECT_TRUE(c->iterations[c->best].worse.empty());
  // The corners (every twelfth feed move, and the rapid's end) end where they were programmed.
  const auto path = pred::build_path(original.parsed.program, original.tp(), m);
  ASSERT_TRUE(path);
  std::size_t stops = 0;
  for (const pred::Segment& g : path->segments) {
    if (!g.stop_at_end) continue;
    ++stops;
    const nc::Move& a = original.tp().moves[g.move];
    const nc::Move* last = nullptr;  // the block's last piece (inserted points split a block)
    for (const nc::Move& b : c->toolpath.moves) last = b.block == a.block ? &b : last;
    ASSERT_NE(last, nullptr);
    for (int axis = 0; axis < kin::kAxisCount; ++axis) EXPECT_EQ(last->end[axis], a.end[axis]) << a.block;
  }
  EXPECT_EQ(stops, 5u);
  // The figures reported are those of the program written: points inserted into the last move
  // (before M30) do not stop the motion (they did inside the compensator, not in the program).
  // Within 0.1 um: the program is written to its own 4 decimals.
  const std::string corrected = corrected_text(original.parsed.program, *c);
  EXPECT_TRUE(test::run(corrected).ok());
  EXPECT_NEAR(nd_of(corrected, original, m).first, c->iterations[c->best].nd_max, 1e-4);
}

TEST(Compensate, BlocksRunTwiceOrStartingAnArcKeepTheirWords) {
  // The shipped demo calls a subprogram twice (M98 P1000 L2) whose plunge starts two arcs: its
  // blocks have one text for both runs, and an arc's start is part of the arc, so they stay
  // as programmed, and so does the retract before the call (its corrected words would carry
  // over into the subprogram's moves, which lack A and B); the rest is corrected, and the
  // figures are the written program's (before both rules: 0.096 mm written, 0.034 predicted).
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const auto [text, original] = example("five_axis_demo");
  ASSERT_TRUE(original.ok()) << original.messages();
  CompensateOptions options;
  options.max_iterations = 3;
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  const std::string corrected = corrected_text(original.parsed.program, *c);
  const std::vector<std::string> a = lines_of(text), b = lines_of(corrected);
  const auto sub = std::find(b.begin(), b.end(), "%1000");
  ASSERT_NE(sub, b.end());
  EXPECT_TRUE(std::equal(sub, b.end(), std::find(a.begin(), a.end(), "%1000")));
  const auto [before, unused] = nd_of(text, original, m);
  const auto [after, unused2] = nd_of(corrected, original, m);
  EXPECT_NEAR(after, c->iterations[c->best].nd_max, 1e-4);
  // Never worse: the corrections that cut ND MAX to 0.039 mm turn the tool axis 0.003-0.07 deg
  // further off at its worst place than the original, so only iteration 1 is written (measured:
  // 0.1247 -> 0.1242 mm).
  EXPECT_LE(after, before);
}

TEST(Compensate, ARetractLeavesTheCorrectedPointAlongItsOwnAxis) {
  // Words carry over to the next block that lacks them: after the corrected last feed point the
  // retract "G00 Z-90" keeps the corrected X Y A B, so that it moves along Z alone, as
  // programmed (a retract that starts inside the part must not move sideways at rapid); the
  // rapid after it, where the tool is clear, gets them back at their programmed values (but Z,
  // which the retract set as programmed).
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const std::string text =
      "G21 G90 G94 G17\nG00 X0 Y0 Z-100 A10 B10\nG01 X10 Y2 F3000\nG01 X20 Y4.5\nG01 X30 Y6\nG00 Z-90\nG00 X0 "
      "Y0\nM30\n";
  const test::Resolved original = test::run(text);
  ASSERT_TRUE(original.ok()) << original.messages();
  CompensateOptions options;
  options.max_iterations = 2;
  // The point before a rapid is met at rest, and corrected only by the ND objective's placement
  // (which here is worse in classical RMS: let it be written all the same).
  options.objective = Objective::kNd;
  options.never_worse = {1e9, 1e9, 1e9};
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  ASSERT_GT(c->best, 0u);
  const std::vector<std::string> b = lines_of(corrected_text(original.parsed.program, *c));
  ASSERT_GE(b.size(), 4u);
  EXPECT_NE(b[b.size() - 4], "G01 X30 Y6");  // corrected
  EXPECT_EQ(b[b.size() - 3], "G00 Z-90");
  EXPECT_EQ(b[b.size() - 2], "G00 X0 Y0 A10.0000 B10.0000");
  // The retract as predicted: from the corrected point, along Z alone.
  const nc::Move& retract = c->toolpath.moves[c->toolpath.moves.size() - 2];
  const nc::Move& last_feed = c->toolpath.moves[c->toolpath.moves.size() - 3];
  ASSERT_EQ(retract.kind, nc::MoveKind::kRapid);
  for (const int axis : {kin::kX, kin::kY, kin::kA, kin::kB}) EXPECT_EQ(retract.end[axis], last_feed.end[axis]) << axis;
  EXPECT_NE(last_feed.end[kin::kX], 30.0);
}

TEST(Compensate, CorpusFiveAxisProgramCompensates) {
  // A LinuxCNC table-table demo on the matching shipped machine: rotary moves of the table, a
  // tilted A, every block ending in a stop; it compensates without error, reads back, and the
  // program written is better than the original (measured 2026-12-25, the demo read in RTCP
  // after its M428: ND MAX 0.150 -> 0.0279 mm after 4 iterations; 0.135 mm while the errors of
  // the tool's second pass along a line were mapped onto its first).
  const auto path = test::corpus_dir() /
                    "linuxcnc-configs/sim/axis/vismach/5axis/table-rotary-tilting/demos/"
                    "xyzac_switchkins_test_2.ngc";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << test::missing_corpus(path);
  const test::Resolved original = test::run(test::slurp(path), {}, path.string());
  ASSERT_TRUE(original.ok()) << original.messages();
  const kin::Machine m = *kin::load_machine("ac-table").machine;
  CompensateOptions options;
  options.max_iterations = 4;
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  const std::string corrected = corrected_text(original.parsed.program, *c);
  const test::Resolved again = test::run(corrected);
  ASSERT_TRUE(again.ok()) << again.messages();
  const double before = nd_of(test::slurp(path), original, m).first, after = nd_of(corrected, original, m).first;
  fmt::print("[ compens. ] {}: ND MAX {:.5f} -> {:.5f} mm\n", path.filename().string(), before, after);
  // The same prediction, measured again from the written text: the words read back to the
  // compensator's moves to the last bit, so it is the same motion. (With the rotary words
  // scaled back by dividing by deg per rad, they ended 1e-16 rad off, and the planned motion
  // parted from t = 17.478 s on, 14 samples longer: ND MAX 1.18e-3 mm apart.)
  EXPECT_NEAR(after, c->iterations[c->best].nd_max, 1e-12);
  EXPECT_LT(after, 0.9 * before);
}

}  // namespace
}  // namespace ndcomp::comp
