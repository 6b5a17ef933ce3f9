// The ideal path is the program's own geometry (issue 17): with the interpolator's smoothing
// filters off and perfect drives, a program's predicted tool lies on its ideal path; a 3-axis
// ramp is neither bulged nor "corrected" into the part; the written program is never worse.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "ndcomp/compensator/compensate.hpp"
#include "ndcomp/estimator/ideal_path.hpp"
#include "ndcomp/predictor/path.hpp"
#include "ndcomp/predictor/simulate.hpp"
#include "test_support.hpp"

namespace ndcomp::comp {
namespace {

/// The machine with its smoothing filters off (one period each: the command is the plan).
kin::Machine unfiltered(const char* name) {
  kin::Machine m = *kin::load_machine(name).machine;
  m.interpolator.acceleration_filter_s = m.interpolator.period_s;
  m.interpolator.jerk_filter_s = m.interpolator.period_s;
  return m;
}

/// The farthest a feed sample's command tool tip lies from the program's ideal path [mm], and
/// its tool axis from the ideal one there [rad]; the samples counted.
struct OffPath {
  double tip_mm = 0, axis_rad = 0;
  std::size_t samples = 0;
};
OffPath command_off_path(const test::Resolved& r, const kin::Machine& m) {
  const auto path = pred::build_path(r.parsed.program, r.tp(), m);
  EXPECT_TRUE(path) << path.error();
  pred::DensifyOptions fine;
  fine.chord_mm = 1e-7;  // the chords' own error well below the 1e-6 mm asked
  const pred::ProgrammedPath programmed = pred::programmed_path(m, *path, fine);
  const est::IdealPath ideal(programmed.tips, programmed.axes, {}, programmed.breaks);
  OffPath off;
  const auto summary = pred::simulate(r.parsed.program, r.tp(), m, [&](const kin::TraceSample& s) {
    if (s.rapid) return;
    const est::Foot f = ideal.foot(s.command_pose.tip);
    off.tip_mm = std::max(off.tip_mm, f.distance);
    off.axis_rad = std::max(off.axis_rad, est::angle_between(ideal.axis(f.piece, f.u), s.command_pose.axis));
    ++off.samples;
  });
  EXPECT_TRUE(summary) << summary.error();
  return off;
}

TEST(ProgrammedGeometry, TheUnfilteredCommandOfEveryProgramLiesOnItsIdealPath) {
  struct Case {
    std::filesystem::path file;
    const char* machine;
  };
  const auto examples = std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples";
  std::vector<Case> cases = {{examples / "s-path.nc", "ab-table"},
                             {examples / "s-path-rtcp.nc", "ab-table"},
                             {examples / "butterfly.nc", "ab-table"},
                             {examples / "butterfly-rtcp.nc", "ab-table"},
                             {examples / "five_axis_demo.nc", "ab-table"}};
  // Corpus programs of lines and arcs in several planes, and a five-axis one (skipped without
  // the corpus).
  for (const char* name : {"linuxcnc-nc_files/arcspiral.ngc",
                           "linuxcnc-configs/sim/axis/vismach/5axis/table-rotary-tilting/demos/"
                           "xyzac_switchkins_test_2.ngc"}) {
    const auto file = test::corpus_dir() / name;
    if (std::filesystem::exists(file))
      cases.push_back({file, std::string(name).find("xyzac") != std::string::npos ? "xyzac-trt" : "ab-table"});
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file.string());
    const test::Resolved r = test::run(test::slurp(c.file), {}, c.file.string());
    ASSERT_TRUE(r.ok()) << r.messages();
    const OffPath off = command_off_path(r, unfiltered(c.machine));
    fmt::print("[ geometry ] {}: {} samples, tip {:.2e} mm, axis {:.2e} rad off the ideal path\n",
               c.file.filename().string(), off.samples, off.tip_mm, off.axis_rad);
    EXPECT_GT(off.samples, 100u);
    EXPECT_LT(off.tip_mm, 1e-6);
    // The ideal path is a curve of the tool tip: where the tip stands still while the table
    // turns under RTCP (the xyzac demo's "G1 C45" and "G1 A20" at X0 Y0, on the C axis) it
    // holds one tool axis for that point, and the demo passes X0 Y0 again and again with other
    // axes, so the nearest point there says nothing of the axis (0.70 rad). Elsewhere the axis
    // is within the chords' 1e-6 rad.
    if (c.file.filename() != "xyzac_switchkins_test_2.ngc") {
      EXPECT_LT(off.axis_rad, 2e-6);
    }
  }
}

/// A 3-axis ramp as CAM writes it (the case of issue 17): a long pass at F600, then short blocks
/// climbing out, a retract and a return.
constexpr const char* kRamp =
    "G21 G90 G94 G17\nG00 X0 Y0 Z5\nG01 Z0 F600\nG01 X64.5\nG01 X65.25 Z0.068\nG01 X66 Z0.397\n"
    "G01 X66.375 Z0.609\nG01 X66.75 Z0.846\nG01 X67.125 Z1.1\nG00 Z5\nG00 X0 Y0\nM30\n";

TEST(ProgrammedGeometry, ARampIsCorrectedWithItsOwnLettersAndNeverWorse) {
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const test::Resolved original = test::run(kRamp);
  ASSERT_TRUE(original.ok()) << original.messages();
  const auto c = compensate(original.parsed.program, original.tp(), m);
  ASSERT_TRUE(c) << c.error();
  const Iteration& before = c->iterations.front();
  const Iteration& after = c->iterations[c->best];
  fmt::print("[ geometry ] ramp: classical MAX {:.6f} -> {:.6f} mm, ND MAX {:.6f} -> {:.6f} mm, iteration {}\n",
             before.classic_max, after.classic_max, before.nd_max, after.nd_max, c->best);
  // The original's error is the servo's few micrometres, not a bulge of a curve through the
  // block ends (1.4 mm before).
  EXPECT_LT(before.classic_max, 0.02);
  EXPECT_LE(after.classic_max, before.classic_max + 1e-3);
  EXPECT_LE(after.nd_max, before.nd_max + 1e-3);
  EXPECT_LE(after.classic_rms, 1.01 * before.classic_rms);
  EXPECT_LE(after.nd_rms, 1.01 * before.nd_rms);
  EXPECT_TRUE(after.worse.empty()) << after.worse;
  // No letter the program never used, and the rapids as programmed.
  const std::string text = corrected_text(original.parsed.program, *c);
  for (const char letter : {'A', 'B', 'C'}) EXPECT_EQ(text.find(letter), std::string::npos) << text;
  EXPECT_NE(text.find("\nG00 Z5\nG00 X0 Y0\n"), std::string::npos) << text;
}

TEST(ProgrammedGeometry, AProgramThatCannotBeImprovedIsWrittenBackUnchanged) {
  // Allowing nothing worse at all (no round-off either) on the five-axis demo, whose first two
  // corrections are each worse somewhere (ND RMS, then orientation MAX): no iteration
  // qualifies, and the reason is given.
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const auto file = std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / "five_axis_demo.nc";
  const test::Resolved original = test::run(test::slurp(file));
  ASSERT_TRUE(original.ok()) << original.messages();
  CompensateOptions options;
  options.max_iterations = 2;
  options.never_worse = {0, 0, 0};
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  for (const Iteration& it : c->iterations) fmt::print("[ geometry ] demo: {}\n", it.worse.empty() ? "-" : it.worse);
  EXPECT_EQ(c->best, 0u);
  EXPECT_NE(c->unchanged.find("worse"), std::string::npos) << c->unchanged;
  EXPECT_EQ(c->points, 0u);
  EXPECT_EQ(corrected_text(original.parsed.program, *c, {}), original.parsed.program.source);
}

TEST(ProgrammedGeometry, NoBlockRunsFasterThanTheBlockTime) {
  // 200 blocks of 0.002 mm at F6000 (the look-ahead over all of them): the jerk-limited plan
  // takes 0.68 s over them (measured), 2 ms or more a block; with a 5 ms block time at least 1 s,
  // and no block is left within 5 ms.
  kin::Machine m = *kin::load_machine("ab-table").machine;
  m.interpolator.lookahead_blocks = 1000;
  std::string text = "G21 G90 G94 G17\nG00 X0 Y0 Z-100 A0 B0\n";
  for (int i = 1; i <= 200; ++i) text += fmt::format("G01 X{:.3f} F6000\n", 0.002 * i);
  text += "M30\n";
  const test::Resolved r = test::run(text);
  ASSERT_TRUE(r.ok()) << r.messages();
  for (const double block_time : {0.0, 0.005}) {
    m.interpolator.block_time_s = block_time;
    double first = -1, last = 0, shortest = 1;
    std::uint32_t line = 0;
    double entered = 0;
    const auto summary = pred::simulate(r.parsed.program, r.tp(), m, [&](const kin::TraceSample& s) {
      if (s.rapid || s.line < 3) return;
      if (first < 0) first = entered = s.t;
      if (s.line != line) {
        if (line >= 3 && line < 202) shortest = std::min(shortest, s.t - entered);
        line = s.line;
        entered = s.t;
      }
      last = s.t;
    });
    ASSERT_TRUE(summary) << summary.error();
    fmt::print("[ geometry ] block time {} s: 0.4 mm in {:.3f} s, shortest block {:.4f} s\n", block_time, last - first,
               shortest);
    if (block_time > 0) {
      EXPECT_GE(last - first, 200 * block_time - 0.002);
      EXPECT_GE(shortest, block_time - 1e-9);
    } else {
      EXPECT_LT(last - first, 0.9);
      EXPECT_LT(shortest, 0.005);
    }
  }
}

TEST(ProgrammedGeometry, InsertedBlocksAreNoShorterThanTheBlockTime) {
  // The S-path under G93 on a machine whose controller takes 4 ms a block: no inserted block's
  // time (60 / F under G93) is shorter (with the default 1 ms, 2.9 ms blocks are inserted).
  kin::Machine m = *kin::load_machine("ab-table").machine;
  m.interpolator.block_time_s = 0.004;
  const auto file = std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / "s-path.nc";
  const test::Resolved original = test::run(test::slurp(file));
  ASSERT_TRUE(original.ok()) << original.messages();
  CompensateOptions options;
  options.max_iterations = 3;
  const auto c = compensate(original.parsed.program, original.tp(), m, options);
  ASSERT_TRUE(c) << c.error();
  ASSERT_GT(c->iterations[c->best].inserted, 0u);
  const test::Resolved again = test::run(corrected_text(original.parsed.program, *c));
  ASSERT_TRUE(again.ok()) << again.messages();
  double shortest = 1;
  for (const nc::Move& mv : again.tp().moves) {
    const std::string_view line = again.parsed.program.text(again.parsed.program.blocks[mv.block]);
    if (mv.feed_mode != nc::FeedMode::kInverseTime || line.find("inserted") == std::string_view::npos) continue;
    shortest = std::min(shortest, 1 / mv.feed);  // feed [1/s]: the block takes 1 / feed
  }
  fmt::print("[ geometry ] S-path, 4 ms block time: shortest inserted block {:.4f} s\n", shortest);
  EXPECT_GE(shortest, 0.004 - 1e-6);
}

}  // namespace
}  // namespace ndcomp::comp
