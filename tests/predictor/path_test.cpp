// The programmed path's points: where each segment of the path ends among them.
#include "ndcomp/predictor/path.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/predictor/identify.hpp"
#include "ndcomp/predictor/planner.hpp"
#include "ndcomp/predictor/simulate.hpp"
#include "test_support.hpp"

namespace ndcomp::pred {
namespace {

TEST(ProgrammedPath, EachSegmentKnowsThePointItEndsAt) {
  // Two feed runs after rapids, an axis move that turns the tool (points every degree inside),
  // an arc (every 2 degrees), a dwell, a zero-length move, and a rapid at the end.
  const test::Resolved r = test::run(
      "G21 G90 G17\nG00 X0 Y0 Z10 A0 B0\nG01 Z0 F500\nG01 X10 A5\nG02 X20 Y0 I5 J0\nG04 P0.5\nG01 X20\n"
      "G00 Z10\nG00 X30\nG01 Z0\nG01 Y5\nG00 Z20\nM30\n");
  ASSERT_TRUE(r.ok()) << r.messages();
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const auto path = build_path(r.parsed.program, r.tp(), m);
  ASSERT_TRUE(path) << path.error();
  const ProgrammedPath p = programmed_path(m, *path);
  ASSERT_EQ(p.ends.size(), path->segments.size());
  ASSERT_EQ(p.breaks.size(), 2u);
  std::size_t feed = 0, starts = 0;
  for (std::size_t i = 0; i < path->segments.size(); ++i) {
    const Segment& g = path->segments[i];
    if (p.ends[i] == ProgrammedPath::kNoPoint) {
      EXPECT_TRUE(g.kind == Segment::Kind::kDwell || g.rapid) << i;
      continue;
    }
    // The point is the segment's end pose...
    EXPECT_LT((p.tips[p.ends[i]] - kin::forward(m, g.q1).tip).norm(), 1e-12) << i;
    if (g.rapid) {  // ...and a rapid's is the start of the feed run after it
      EXPECT_TRUE(std::binary_search(p.breaks.begin(), p.breaks.end(), p.ends[i])) << i;
      ++starts;
    } else {
      ++feed;
    }
  }
  EXPECT_EQ(starts, 2u);
  EXPECT_EQ(feed, 5u);  // Z0, X10 A5, the arc, Z0, Y5 (the zero-length X20 is no segment)
  EXPECT_EQ(p.ends.back(), ProgrammedPath::kNoPoint);  // the last rapid starts nothing
}

TEST(Options, ThePredictorsOptionsNameTheFieldThatIsOutOfRange) {
  EXPECT_EQ(DensifyOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(IdentifyOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(PlannerOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(SimulateOptions{}.invalid(), std::nullopt);
  DensifyOptions d;
  d.chord_mm = 1e-8;
  EXPECT_EQ(d.invalid(), "chord_mm 1e-08 should be in [1e-7, 1]");
  IdentifyOptions i;
  i.starts = 6;
  EXPECT_EQ(i.invalid(), "starts 6 should be in [1, 5] (the file's values and four scalings)");
  PlannerOptions p;
  p.longest_motion_s = 0;
  EXPECT_EQ(p.invalid(), "longest_motion_s 0 should be > 0");
  SimulateOptions s;
  s.max_settle_s = -1;
  EXPECT_EQ(s.invalid(), "max_settle_s -1 should be >= 0");
  // The entry points refuse them (a contract violation).
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  EXPECT_THROW((void)programmed_path(m, Path{}, d), std::invalid_argument);
  EXPECT_THROW((void)identify(m, kin::Trace{}, i), std::invalid_argument);
}

}  // namespace
}  // namespace ndcomp::pred
