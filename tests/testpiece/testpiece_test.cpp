// Test pieces: the emitted programs re-parse cleanly, their blocks lie on the designed curves,
// consecutive blocks keep the chord tolerance, and the rotary axes move as designed.
#include "ndcomp/testpiece/testpiece.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "ndcomp/core/units.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/resolve.hpp"

namespace ndcomp::testpiece {
namespace {

struct Case {
  std::string piece;
  std::string machine;
  bool rtcp;
};

TestPiece make(const std::string& name) { return name == "s-path" ? s_path() : butterfly(); }

kin::JointVector joints(const nc::Move& m) {
  kin::JointVector q;
  for (int i = 0; i < kin::kAxisCount; ++i) q[i] = m.end[i];
  return q;
}

class Program : public ::testing::TestWithParam<Case> {};

TEST_P(Program, BlocksLieOnTheDesignedCurve) {
  const Case& c = GetParam();
  const TestPiece piece = make(c.piece);
  const kin::Machine machine = *kin::load_machine(c.machine).machine;
  ProgramOptions o;
  o.rtcp = c.rtcp;
  const auto text = program(piece, machine, o);
  ASSERT_TRUE(text) << text.error();
  // Re-parses with no diagnostic at all.
  const auto parsed = nc::parse("piece.nc", *text);
  ASSERT_TRUE(parsed.diagnostics.empty()) << parsed.diagnostics[0].format();
  const auto resolved = nc::resolve(parsed.program);
  ASSERT_TRUE(resolved.diagnostics.empty()) << resolved.diagnostics[0].format();
  const auto& moves = resolved.toolpath.moves;
  const std::vector<CurvePoint> points = sample(piece, o.chord_tolerance_mm);
  ASSERT_EQ(moves.size(), points.size() + 2);  // approach rapid, points, retract
  double worst_tip = 0, worst_axis = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const nc::Move& m = moves[i + 1];
    const kin::ToolPose design = piece.at(points[i].u);
    kin::ToolPose got;
    if (c.rtcp) {
      EXPECT_EQ(m.tool_length, nc::ToolLength::kRtcp);
      got.tip = Eigen::Vector3d(m.end[0], m.end[1], m.end[2]);
      got.axis = kin::forward(machine, joints(m)).axis;
    } else {
      EXPECT_EQ(m.feed_mode, i == 0 ? nc::FeedMode::kPerMinute : nc::FeedMode::kInverseTime);
      got = kin::forward(machine, joints(m));
    }
    worst_tip = std::max(worst_tip, (got.tip - design.tip).norm());
    // atan2 of cross and dot: acos loses 1e-8 rad near 0.
    worst_axis = std::max(worst_axis, std::atan2(got.axis.cross(design.axis).norm(), got.axis.dot(design.axis)));
  }
  EXPECT_LT(worst_tip, 1e-6) << "mm";
  EXPECT_LT(worst_axis, 1e-9) << "rad";
}

TEST(Program, InverseTimeFeedsGiveTheProgrammedTipFeed) {
  for (const char* name : {"s-path", "butterfly"}) {
    const kin::Machine machine = *kin::load_machine("ab-table").machine;
    ProgramOptions o;
    o.feed_mm_per_min = 1500;
    const auto parsed = nc::parse("piece.nc", *program(make(name), machine, o));
    const auto resolved = nc::resolve(parsed.program);
    const auto& moves = resolved.toolpath.moves;
    for (std::size_t i = 2; i + 1 < moves.size(); ++i) {
      const Eigen::Vector3d a = kin::forward(machine, joints(moves[i - 1])).tip;
      const Eigen::Vector3d b = kin::forward(machine, joints(moves[i])).tip;
      const double minutes = 1.0 / (moves[i].feed * units::kSecondsPerMinute);  // F [1/min]
      ASSERT_NEAR((b - a).norm() / minutes, o.feed_mm_per_min, o.feed_mm_per_min * 1e-5) << name << " " << i;
    }
  }
}

TEST(Program, ShippedExamplesAreTheGeneratorsOutput) {
  const kin::Machine machine = *kin::load_machine("ab-table").machine;
  for (const char* name : {"s-path", "butterfly"}) {
    for (bool rtcp : {false, true}) {
      ProgramOptions o;
      o.rtcp = rtcp;
      o.tool_version = NDCOMP_VERSION_FOR_TESTS;
      const std::string file = fmt::format("{}/examples/{}{}.nc", NDCOMP_SOURCE_DIR, name, rtcp ? "-rtcp" : "");
      std::ifstream in(file, std::ios::binary);
      ASSERT_TRUE(in) << file;
      const std::string shipped((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      EXPECT_EQ(shipped, *program(make(name), machine, o)) << file << ": regenerate with the README's commands";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Pieces, Program,
                         ::testing::Values(Case{"s-path", "ab-table", false}, Case{"s-path", "ab-table", true},
                                           Case{"butterfly", "ab-table", false}, Case{"butterfly", "ab-table", true},
                                           Case{"s-path", "ac-table", false}, Case{"s-path", "bc-table", false},
                                           Case{"s-path", "head-head", false}, Case{"s-path", "head-table", false},
                                           Case{"butterfly", "head-head", false},
                                           Case{"butterfly", "head-table", true}),
                         [](const auto& param_info) {
                           std::string s = fmt::format("{}_{}_{}", param_info.param.piece, param_info.param.machine,
                                                       param_info.param.rtcp ? "rtcp" : "axes");
                           std::replace(s.begin(), s.end(), '-', '_');
                           return s;
                         });

class Piece : public ::testing::TestWithParam<std::string> {};

TEST_P(Piece, ConsecutiveBlocksKeepTheChordTolerance) {
  const TestPiece piece = make(GetParam());
  for (double tol : {0.001, 0.01}) {
    const auto points = sample(piece, tol);
    double worst = 0;
    for (std::size_t i = 1; i < points.size(); ++i) {
      const Eigen::Vector3d a = points[i - 1].pose.tip, b = points[i].pose.tip, d = b - a;
      for (int k = 1; k < 64; ++k) {  // four times denser than the sampler's own probes
        const double u = points[i - 1].u + (points[i].u - points[i - 1].u) * k / 64.0;
        const Eigen::Vector3d p = piece.at(u).tip;
        const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
        worst = std::max(worst, (p - (a + t * d)).norm());
      }
    }
    EXPECT_LE(worst, tol * 1.001) << GetParam() << " at tolerance " << tol;
  }
}

INSTANTIATE_TEST_SUITE_P(Both, Piece, ::testing::Values("s-path", "butterfly"), [](const auto& param_info) {
  return param_info.param == "s-path" ? std::string("s_path") : std::string("butterfly");
});

TEST(SPath, GeometryAsDesigned) {
  const TestPiece s = s_path();
  // Tip on the bottom guide curve z = 0, x from -90 to 90, 30 mm S amplitude.
  EXPECT_NEAR(s.at(0).tip.x(), -90, 1e-12);
  EXPECT_NEAR(s.at(1).tip.x(), 90, 1e-12);
  EXPECT_NEAR(s.at(0.25).tip.y(), 30, 1e-12);
  for (double u = 0; u <= 1; u += 0.01) EXPECT_NEAR(s.at(u).tip.z(), 0, 1e-12);
  // The ruling leans one way at the start, is vertical in the middle, leans the other way at
  // the end (the guide curves' projections cross at u = 1/2).
  const Eigen::Vector3d tangent_mid(180, 30 * 2 * std::numbers::pi * std::cos(std::numbers::pi), 0);
  const Eigen::Vector3d across_mid = Eigen::Vector3d(-tangent_mid.y(), tangent_mid.x(), 0).normalized();
  EXPECT_NEAR(s.at(0.5).axis.dot(across_mid), 0, 1e-12);
  EXPECT_GT(s.at(0.0).axis.head<2>().norm(), 0.3);                       // 37 deg from vertical
  EXPECT_GT(s.at(1.0).axis.head<2>().norm(), 0.3);                       // 21 deg
  EXPECT_LT(s.at(0.0).axis.head<2>().dot(s.at(1.0).axis.head<2>()), 0);  // opposite sides
}

TEST(SPath, BothRotaryAxesMoveSubstantially) {
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const auto parsed = nc::parse("s.nc", *program(s_path(), m, {}));
  const auto r = nc::resolve(parsed.program);
  for (int axis : {kin::kA, kin::kB}) {
    double lo = 1e9, hi = -1e9;
    for (const auto& mv : r.toolpath.moves) {
      lo = std::min(lo, mv.end[axis]);
      hi = std::max(hi, mv.end[axis]);
    }
    EXPECT_GT(units::rad_to_deg(hi - lo), 30) << kin::kAxisLetters[axis];
  }
}

TEST(Butterfly, RotaryAxesFollowThePapersLaw) {
  // On the ab-table the inverse kinematics gives back A = 20 sin(2 pi u), B = 20 cos(2 pi u).
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  const TestPiece b = butterfly();
  const auto points = sample(b, 0.001);
  kin::JointVector previous = kin::JointVector::Zero();
  for (const auto& p : points) {
    const auto s = kin::inverse(m, p.pose, previous);
    ASSERT_TRUE(s) << s.error();
    previous = s->q;
    ASSERT_NEAR(units::rad_to_deg(s->q[kin::kA]), 20 * std::sin(2 * std::numbers::pi * p.u), 1e-9);
    ASSERT_NEAR(units::rad_to_deg(s->q[kin::kB]), 20 * std::cos(2 * std::numbers::pi * p.u), 1e-9);
  }
  // 58 mm across, tilted 10 deg: z = y tan 10 deg.
  double lo = 1e9, hi = -1e9;
  for (const auto& p : points) {
    lo = std::min(lo, p.pose.tip.x());
    hi = std::max(hi, p.pose.tip.x());
    ASSERT_NEAR(p.pose.tip.z(), p.pose.tip.y() * std::tan(units::deg_to_rad(10)), 1e-9);
  }
  EXPECT_GT(hi - lo, 40);
  EXPECT_LT(hi - lo, 100);
}

TEST(Program, UnreachablePoseIsAClearError) {
  // A head-head whose B reaches only +-5 deg cannot tilt the tool 26 deg for the S-path.
  std::string text = kin::builtin_machines()[3].second;  // head-head
  text.replace(text.find("min = -105.0"), 12, "min = -5.0");
  text.replace(text.find("max = 105.0"), 11, "max = 5.0");
  const auto m = kin::parse_machine("tight.toml", text);
  ASSERT_TRUE(m.machine) << m.diagnostics[0].format();
  const auto r = program(s_path(), *m.machine, {});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("s-path at u = 0.000000 on head-head: tool axis"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("outside its limits -5.0000 .. 5.0000 deg"), std::string::npos) << r.error();
}

TEST(Options, TestPiecesRefuseOptionsTheyCannotUse) {
  EXPECT_EQ(ProgramOptions{}.invalid(), std::nullopt);
  EXPECT_EQ(ExcitationOptions{}.invalid(), std::nullopt);
  ProgramOptions o;
  o.chord_tolerance_mm = 2;
  EXPECT_EQ(o.invalid(), "chord_tolerance_mm 2 should be in [1e-6, 1]");
  o = {};
  o.feed_mm_per_min = 0;
  EXPECT_EQ(o.invalid(), "feed_mm_per_min 0 should be > 0");
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  EXPECT_THROW((void)program(s_path(), m, o), std::invalid_argument);
}

}  // namespace
}  // namespace ndcomp::testpiece
