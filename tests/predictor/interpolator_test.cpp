// The interpolator: limits seen by finite differences, end points, durations, RTCP geometry,
// feed modes, arcs, dwell, and errors for what a machine cannot do.
#include "ndcomp/predictor/interpolator.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "machine_logs.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/kinematics/kinematics.hpp"
#include "ndcomp/predictor/simulate.hpp"
#include "test_support.hpp"

namespace ndcomp::pred {
namespace {

kin::Machine machine(const std::string& name = kin::kDefaultMachine) {
  auto r = kin::load_machine(name);
  EXPECT_TRUE(r.machine) << name;
  return *r.machine;
}

/// A machine read from the default one's text with TOML appended to its [interpolator].
kin::Machine machine_with(const std::string& interpolator) {
  std::string text;
  for (const auto& [name, t] : kin::builtin_machines()) {
    if (name == kin::kDefaultMachine) text = t;
  }
  const auto at = text.find("[interpolator]");
  text = text.substr(0, at) + "[interpolator]\n" + interpolator + "\n";
  auto r = kin::parse_machine("test.toml", text);
  EXPECT_TRUE(r.machine) << (r.diagnostics.empty() ? "" : r.diagnostics[0].format());
  return *r.machine;
}

struct Predicted {
  test::Resolved resolved;
  Plan plan;
};

Predicted plan_of(const std::string& text, const kin::Machine& m) {
  Predicted p{test::run(text), {}};
  EXPECT_TRUE(p.resolved.ok()) << p.resolved.messages();
  auto path = build_path(p.resolved.parsed.program, p.resolved.tp(), m);
  EXPECT_TRUE(path) << (path ? "" : path.error());
  auto plan = plan_feed(std::move(*path), m);
  EXPECT_TRUE(plan) << (plan ? "" : plan.error());
  p.plan = std::move(*plan);
  return p;
}

std::vector<CommandSample> samples(const kin::Machine& m, const Plan& plan) {
  std::vector<CommandSample> out;
  Interpolator ip(m, plan);
  CommandSample c;
  while (ip.next(c)) out.push_back(c);
  return out;
}

void expect_within_limits(const kin::Machine& m, Interpolator& ip, const std::string& what) {
  const CommandExtremes e = command_extremes(m, ip);
  for (int k = 0; k < kin::kAxisCount; ++k) {
    if (!m.has_axis[k]) continue;
    const kin::AxisLimits& l = m.limits[k];
    EXPECT_LE(e.velocity[k], l.velocity * (1 + 1e-9)) << what << " axis " << kin::kAxisLetters[k];
    EXPECT_LE(e.acceleration[k], l.acceleration * (1 + 1e-9)) << what << " axis " << kin::kAxisLetters[k];
    EXPECT_LE(e.jerk[k], l.jerk * (1 + 1e-9)) << what << " axis " << kin::kAxisLetters[k];
  }
}

void expect_within_limits(const kin::Machine& m, const Plan& plan, const std::string& what) {
  Interpolator ip(m, plan);
  expect_within_limits(m, ip, what);
}

std::string example(const char* name) {
  return test::slurp(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples" / (std::string(name) + ".nc"));
}

TEST(Interpolator, ShippedExamplesStayWithinEveryAxisLimit) {
  const kin::Machine m = machine();
  for (const char* name : {"s-path", "s-path-rtcp", "butterfly", "butterfly-rtcp", "five_axis_demo"}) {
    Predicted p = plan_of(example(name), m);
    expect_within_limits(m, p.plan, name);
  }
}

/// The shipped machine whose rotary axes are the ones a program uses.
std::optional<std::string> machine_for(std::uint8_t axes_used) {
  const bool a = axes_used >> nc::kA & 1, b = axes_used >> nc::kB & 1, c = axes_used >> nc::kC & 1;
  if (a && c) return "xyzac-trt";  // LinuxCNC's A/C demos are programs of its xyzac-trt sim
  if (b && c) return "bc-table";
  if (a || b) return "ab-table";
  return std::nullopt;
}

TEST(Interpolator, CorpusFiveAxisProgramsStayWithinEveryAxisLimit) {
  namespace fs = std::filesystem;
  const fs::path root = test::corpus_dir();
  if (!fs::exists(root)) GTEST_SKIP() << test::missing_corpus(root);
  int planned = 0, refused = 0;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file() || e.path().extension() == ".md") continue;
    if (e.file_size() > 2'000'000) continue;
    const std::string text = test::slurp(e.path());
    test::Resolved r = test::run(text, {}, e.path().string());
    if (!r.ok()) continue;
    const auto name = machine_for(r.tp().axes_used);
    if (!name) continue;
    kin::Machine m = machine(*name);
    auto path = build_path(r.parsed.program, r.tp(), m);
    if (!path) {
      EXPECT_NE(path.error().find(e.path().string() + ":"), std::string::npos) << path.error();
      ++refused;
      if (path.error().find("outside its limits") == std::string::npos) continue;
      // Beyond the shipped machine's travel: plan it on the same machine without travel limits.
      for (kin::AxisLimits& l : m.limits) l.continuous = true;
      path = build_path(r.parsed.program, r.tp(), m);
      ASSERT_TRUE(path) << path.error();
    }
    auto plan = plan_feed(std::move(*path), m);
    ASSERT_TRUE(plan) << e.path() << ": " << plan.error();
    expect_within_limits(m, *plan, e.path().string());
    ++planned;
  }
  fmt::print(
      "[ corpus   ] five-axis programs: {} planned within limits, {} refused by the shipped "
      "machine (those beyond its travel planned without travel limits)\n",
      planned, refused);
  EXPECT_GE(planned, 12);
}

TEST(Interpolator, StraightMoveTakesTheSCurveDuration) {
  // Rest to rest with cruise and full acceleration: T = L/v + v/a + a/j (X: a 500, j 5000).
  const double length = 100, v = 100, expected = length / v + v / 500.0 + 500.0 / 5000.0;
  for (const auto& [filters, extra] : {std::pair{"acceleration_filter = 0.001\njerk_filter = 0.001", 0},
                                       std::pair{"acceleration_filter = 0.016\njerk_filter = 0.008", 22}}) {
    const kin::Machine m = machine_with(filters);
    Predicted p = plan_of("G21 G90 G94 G01 X100 F6000\n", m);
    const auto s = samples(m, p.plan);
    std::size_t arrived = 0;
    while (arrived < s.size() && s[arrived].q[kin::kX] != length) ++arrived;
    ASSERT_LT(arrived, s.size());
    const double t = static_cast<double>(arrived) * m.interpolator.period_s;
    EXPECT_GE(t, expected + extra * 1e-3 - 1e-9) << filters;
    EXPECT_LE(t, expected + extra * 1e-3 + 1e-3 + 1e-9) << filters;
  }
}

TEST(Interpolator, ExactStopsReachTheirEndPointsAndEveryBlockEndsOnItsEndPoint) {
  const kin::Machine m = machine();
  for (const char* name : {"five_axis_demo", "s-path", "butterfly-rtcp"}) {
    Predicted p = plan_of(example(name), m);
    const auto s = samples(m, p.plan);
    const auto& seg = p.plan.path.segments;
    std::size_t k = 0, stops = 0;
    for (std::size_t i = 0; i < seg.size(); ++i) {
      EXPECT_EQ(axes_at(m, seg[i], seg[i].length), seg[i].q1);
      if (seg[i].kind != Segment::Kind::kDwell) {
        const SCurve& c = p.plan.profiles[i];
        EXPECT_NEAR(c.at(c.duration()).position, seg[i].length, 1e-9 * std::max(1.0, seg[i].length));
      }
      if (!seg[i].stop_at_end) continue;
      while (k < s.size() && (s[k].q - seg[i].q1).cwiseAbs().maxCoeff() > 1e-12) ++k;
      EXPECT_LT(k, s.size()) << name << " line " << seg[i].line;
      ++stops;
    }
    EXPECT_GE(stops, 2u) << name;
  }
}

/// Distance from a point to the segment a-b.
double to_line(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double u = d.squaredNorm() > 0 ? std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0;
  return (a + u * d - p).norm();
}

TEST(Interpolator, RtcpTipStaysOnTheProgrammedLines) {
  const kin::Machine m = machine();
  for (const char* name : {"s-path-rtcp", "butterfly-rtcp"}) {
    Predicted p = plan_of(example(name), m);
    const auto& seg = p.plan.path.segments;
    double worst_path = 0, worst_command = 0;
    for (const CommandSample& c : samples(m, p.plan)) {
      const Segment& g = seg[c.path_segment];
      if (g.kind != Segment::Kind::kTipLine) continue;
      worst_path = std::max(worst_path, to_line(kin::forward(m, c.path).tip, g.p0, g.p1));
      // After the filters the command cuts the corners a little; measure by how much.
      const Eigen::Vector3d tip = kin::forward(m, c.q).tip;
      double d = 1e9;
      for (std::size_t i = c.segment > 0 ? c.segment - 1 : 0; i < std::min<std::size_t>(seg.size(), c.segment + 2u);
           ++i) {
        if (seg[i].kind == Segment::Kind::kTipLine) d = std::min(d, to_line(tip, seg[i].p0, seg[i].p1));
      }
      if (d < 1e9) worst_command = std::max(worst_command, d);
    }
    EXPECT_LE(worst_path, 1e-9) << name;
    EXPECT_LE(worst_command, 0.005) << name;
    fmt::print("[ rtcp     ] {}: path points {:.2e} mm, filtered command {:.2e} mm off the lines\n", name, worst_path,
               worst_command);
  }
}

TEST(Interpolator, JunctionCapsAreZeroAtStopsAndFallAsTheJunctionTurns) {
  // Three blocks at F6000 (100 mm/s): straight on, then a 2 deg turn, then a 60 deg corner.
  const kin::Machine m = machine();
  const auto turned = [](double deg) {
    const double r = deg * units::kRadPerDeg;
    return fmt::format("X{:.6f} Y{:.6f}", 20 + 10 * std::cos(r), 10 * std::sin(r));
  };
  const Predicted p = plan_of(fmt::format("G21 G90 G94 G01 X0 Y0 Z-100 A0 B0 F6000\nG01 X10\nG01 X20\nG01 {}\n"
                                          "G01 X40 Y{:.6f}\nM30\n",
                                          turned(2), 20 * std::tan(60 * units::kRadPerDeg)),
                              m);
  const std::vector<double>& cap = p.plan.junction_cap;
  ASSERT_EQ(cap.size(), p.plan.path.segments.size());
  const std::size_t first = 1;         // the segment after the move to the start point
  EXPECT_NEAR(cap[first], 100, 1e-9);  // straight on: the feed, no bound from the geometry
  EXPECT_LT(cap[first + 1], 99);       // a 2 deg turn at 100 mm/s: the X and Y velocity steps
  EXPECT_GT(cap[first + 1], 0);
  EXPECT_TRUE(p.plan.path.segments[first + 2].stop_at_end);  // the 60 deg corner
  for (std::size_t i = 0; i < cap.size(); ++i) {
    if (p.plan.path.segments[i].stop_at_end) {
      EXPECT_EQ(cap[i], 0) << i;
    }
  }
  EXPECT_TRUE(p.plan.path.segments.back().stop_at_end);
}

TEST(Interpolator, InverseTimeBlocksTakeTheirTime) {
  // 50 collinear blocks of 1 mm, each F600 (0.1 s): once at speed every block takes 0.1 s.
  std::string text = "G21 G90 G93\n";
  for (int i = 1; i <= 50; ++i) text += fmt::format("G01 X{} F600\n", i);
  const kin::Machine m = machine();
  Predicted p = plan_of(text, m);
  const auto& start = p.plan.start_time;
  ASSERT_EQ(start.size(), 50u);
  for (std::size_t i = 10; i < 40; ++i) EXPECT_NEAR(start[i + 1] - start[i], 0.1, 1e-9) << i;
}

TEST(Interpolator, RapidsRunAtTheAxisRapidRate) {
  const kin::Machine m = machine();
  Predicted p = plan_of("G21 G90 G00 X250\n", m);
  Interpolator x(m, p.plan);
  EXPECT_NEAR(command_extremes(m, x).velocity[kin::kX], 250.0, 1e-6);
  Predicted a = plan_of("G21 G90 G00 A60\n", m);  // A: 90 deg/s
  Interpolator ia(m, a.plan);
  EXPECT_NEAR(command_extremes(m, ia).velocity[kin::kA], units::deg_to_rad(90), 1e-8);
}

TEST(Interpolator, ArcsAreInterpolatedOnTheArc) {
  const kin::Machine m = machine();
  Predicted p = plan_of("G21 G90 G17 G01 X20 Y0 F3000\nG02 X20 Y0 I-20 J0\nG18 G03 X0 Z20 I-20 K0\n", m);
  double on_circle = 0;
  int counted = 0;
  for (const CommandSample& c : samples(m, p.plan)) {
    if (p.plan.path.segments[c.path_segment].kind != Segment::Kind::kAxisArc) continue;
    const bool xy = p.plan.path.segments[c.path_segment].normal == kin::kZ;
    const double r = xy ? std::hypot(c.path[kin::kX], c.path[kin::kY]) : std::hypot(c.path[kin::kX], c.path[kin::kZ]);
    on_circle = std::max(on_circle, std::fabs(r - 20));
    ++counted;
  }
  EXPECT_GT(counted, 100);
  EXPECT_LE(on_circle, 1e-9);
  expect_within_limits(m, p.plan, "arcs");
}

TEST(Interpolator, DwellHoldsThePosition) {
  const kin::Machine m = machine();
  Predicted p = plan_of("G21 G90 G01 X10 F600\nG04 P0.5\nG01 X20\n", m);
  std::size_t held = 0, longest = 0;
  for (const CommandSample& c : samples(m, p.plan)) {
    held = c.q[kin::kX] == 10.0 ? held + 1 : 0;
    longest = std::max(longest, held);
  }
  EXPECT_GE(static_cast<double>(longest) * 1e-3, 0.5);
  EXPECT_LE(static_cast<double>(longest) * 1e-3, 0.5 + 0.032 + 0.002);
}

TEST(Interpolator, ExactStopWaitsForTheDrivesInPosition) {
  // The A axis runs without feed-forward and lags a rapid by degrees: the feed move after it
  // starts only once every axis is within the in-position band (0.001 mm | deg by default).
  const std::string text = "G21 G90 G94\nG00 A30\nG01 X10 F600\nM30\n";
  auto first_feed_sample = [&](const kin::Machine& m, kin::TraceSample& before) {
    test::Resolved r = test::run(text);
    EXPECT_TRUE(r.ok()) << r.messages();
    std::size_t first = 0, index = 0;
    kin::TraceSample last;
    auto s = simulate(r.parsed.program, r.tp(), m, [&](const kin::TraceSample& x) {
      if (x.line == 3 && first == 0) {
        first = index;
        before = last;
      }
      last = x;
      ++index;
    });
    EXPECT_TRUE(s) << (s ? "" : s.error());
    return first;
  };
  const kin::Machine m = machine();
  kin::TraceSample at_stop;
  const std::size_t waited = first_feed_sample(m, at_stop);
  for (int k = 0; k < kin::kAxisCount; ++k) {
    const double band = kin::is_rotary(k) ? 0.001 * units::kRadPerDeg : 0.001;
    EXPECT_LE(std::fabs(at_stop.actual[k] - at_stop.command[k]), band) << kin::kAxisLetters[k];
  }
  EXPECT_NEAR(at_stop.command[kin::kA], 30 * units::kRadPerDeg, 1e-12);
  // Without the check the feed move starts while A still lags.
  kin::TraceSample early;
  const std::size_t at_once = first_feed_sample(machine_with("in_position = 1e9"), early);
  EXPECT_GT(std::fabs(early.actual[kin::kA] - early.command[kin::kA]), 0.01 * units::kRadPerDeg);
  EXPECT_GT(waited, at_once + 50);  // tens of ms of settling at Kp 25 1/s
}

TEST(Interpolator, RefusesWhatTheMachineCannotDo) {
  const kin::Machine m = machine();
  struct Case {
    const char* text;
    const char* message;
    std::uint32_t line;  // of the block the error is located at (0: the program as a whole)
  };
  for (const Case& c :
       {Case{"G21 G90 G95 G01 X10 F0.1\n", "test.nc:1: error: feed per revolution (G95)", 1},
        Case{"G21 G90 G01 X400 F100\n", "test.nc:1: error: X 400.0000 mm is outside its limits", 1},
        Case{"G21 G90\nG01 X1 C30 F100\n", "test.nc: error: the program moves C, which machine ab-table", 0},
        Case{"G21 G90\nG01 A150 F100\n", "test.nc:2: error: A 150.0000 deg is outside its limits", 2}}) {
    test::Resolved r = test::run(c.text);
    ASSERT_TRUE(r.ok()) << r.messages();
    auto path = build_path(r.parsed.program, r.tp(), m);
    ASSERT_FALSE(path) << c.text;
    EXPECT_NE(path.error().find(c.message), std::string::npos) << path.error();
    // The place is kept as data, not only in the text.
    EXPECT_EQ(path.failure().diagnostic().file, "test.nc") << c.text;
    EXPECT_EQ(path.failure().diagnostic().location.line, c.line) << c.text;
  }
}

/// A CAM-like five-axis path of `blocks` short lines (0.1-0.2 mm at F1500-1560) with an exact
/// stop, a dwell and a rapid inside: long runs without a stop, where the end speeds depend on
/// segments far ahead.
std::string dense_program(int blocks) {
  std::string text = "G21 G90 G17 G94\nG00 X120 Y0 Z50\nG01 Z-10 F1500\n";
  for (int i = 0; i < blocks; ++i) {
    const double t = i * 1e-3;
    if (i == blocks / 3) text += "G04 P0.05\n";
    if (i == blocks / 2) text += "G09 ";
    if (i == 2 * blocks / 3) text += "G00 Z-9\n";
    text +=
        fmt::format("G01 X{:.4f} Y{:.4f} Z{:.4f} A{:.3f} B{:.3f} F{}\n", 120 * std::cos(t), 80 * std::sin(1.3 * t),
                    -10 + 5 * std::sin(0.7 * t), 25 * std::sin(0.5 * t), 40 * std::cos(0.3 * t), 1500 + (i % 7) * 10);
  }
  return text + "M30\n";
}

/// Reads a program's path as it is built, counting the segments read.
class CountingSource final : public SegmentSource {
 public:
  CountingSource(const test::Resolved& r, const kin::Machine& m) : builder_(r.parsed.program, r.tp(), m) {}
  Expected<bool> next(Segment& out) override {
    auto more = builder_.next(out);
    if (more && *more) ++read;
    return more;
  }
  void rewind() override {
    builder_.rewind();
    read = 0;
  }
  [[nodiscard]] const JointVector& start() const override { return builder_.start(); }
  [[nodiscard]] const std::string& file() const override { return builder_.file(); }
  std::size_t read = 0;

 private:
  PathBuilder builder_;
};

struct Streamed {
  std::vector<CommandSample> samples;
  std::size_t most_ahead = 0;  ///< segments read beyond the one being interpolated
  std::size_t most_held = 0;   ///< planned segments the interpolator held
};

Streamed stream(const test::Resolved& r, const kin::Machine& m, const PlannerOptions& options) {
  CountingSource source(r, m);
  auto planner = repaired_plan(source, m, options);
  EXPECT_TRUE(planner) << (planner ? "" : planner.error());
  Interpolator ip(m, *planner);
  Streamed out;
  CommandSample c;
  while (ip.next(c)) {
    out.samples.push_back(c);
    out.most_ahead = std::max(out.most_ahead, source.read - c.path_segment);
    out.most_held = std::max(out.most_held, ip.held_segments());
  }
  EXPECT_FALSE(ip.error());
  return out;
}

void expect_same_samples(const std::vector<CommandSample>& a, const std::vector<CommandSample>& b,
                         const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool same = a[i].index == b[i].index && a[i].q == b[i].q && a[i].path == b[i].path &&
                      a[i].segment == b[i].segment && a[i].path_segment == b[i].path_segment;
    differ += same ? 0 : 1;
  }
  EXPECT_EQ(differ, 0u) << what << ": samples differ";
}

TEST(Planner, StreamedSamplesEqualThoseOfTheWholePath) {
  // The reference reads the whole path before it plans a segment: the backward pass from the
  // end of the path (or the first stop), as a planner holding the path whole does.
  PlannerOptions whole;
  whole.first_ahead = whole.max_ahead = std::numeric_limits<std::size_t>::max();
  PlannerOptions least;
  least.first_ahead = 2;
  const kin::Machine m = machine();
  std::vector<std::pair<std::string, std::string>> programs{{"dense", dense_program(4000)},
                                                            {"excitation (feed repaired)", test::excitation(2)}};
  for (const char* name : {"s-path", "butterfly-rtcp", "five_axis_demo"}) programs.emplace_back(name, example(name));
  for (const auto& [name, text] : programs) {
    const test::Resolved r = test::run(text);
    ASSERT_TRUE(r.ok()) << r.messages();
    const Streamed reference = stream(r, m, whole);
    EXPECT_GT(reference.samples.size(), 1000u) << name;
    expect_same_samples(stream(r, m, {}).samples, reference.samples, name + ", default look-ahead");
    expect_same_samples(stream(r, m, least).samples, reference.samples, name + ", reading 2 ahead at first");
    const Predicted p = plan_of(text, m);  // plan_feed, held whole
    expect_same_samples(samples(m, p.plan), reference.samples, name + ", plan held whole");
    if (name.starts_with("excitation")) {
      EXPECT_GE(p.plan.repairs, 1);
    }
  }
}

TEST(Planner, FeedRepairsBringTheCommandWithinTheLimits) {
  // The identification program of seed 2 reverses axes at 12,000 mm/min: planned as is, the
  // sampled command of some axis exceeds a limit; the repair lowers the feed of the segments
  // behind each such sample until none does.
  const kin::Machine m = machine();
  const test::Resolved r = test::run(test::excitation(2));
  ASSERT_TRUE(r.ok()) << r.messages();
  PathBuilder source(r.parsed.program, r.tp(), m);
  const FeedCuts none;
  FeedPlanner as_is(source, m, none);
  Interpolator unrepaired(m, as_is);
  const CommandExtremes e = command_extremes(m, unrepaired);
  bool over = false;
  for (int k = 0; k < kin::kAxisCount; ++k) {
    const kin::AxisLimits& l = m.limits[k];
    over =
        over || (m.has_axis[k] && (e.velocity[k] > l.velocity * (1 + 1e-9) ||
                                   e.acceleration[k] > l.acceleration * (1 + 1e-9) || e.jerk[k] > l.jerk * (1 + 1e-9)));
  }
  EXPECT_TRUE(over);
  auto cuts = feed_cuts(source, m);
  ASSERT_TRUE(cuts) << cuts.error();
  EXPECT_GE(cuts->passes, 1);
  const auto cut = std::count_if(cuts->count.begin(), cuts->count.end(), [](std::uint8_t c) { return c > 0; });
  EXPECT_GT(cut, 0);
  EXPECT_LT(cut, 20);  // only those behind the samples over a limit
  source.rewind();
  FeedPlanner repaired(source, m, *cuts);
  Interpolator ip(m, repaired);
  expect_within_limits(m, ip, "repaired");
}

TEST(Planner, ReadsOnlyAsFarAheadAsTheBackwardPassNeeds) {
  const kin::Machine m = machine();
  const test::Resolved r = test::run(dense_program(12000));
  ASSERT_TRUE(r.ok()) << r.messages();
  const Streamed s = stream(r, m, {});
  fmt::print("[ measured ] dense path of 12,000 blocks: read at most {} segments ahead, held at most {}\n",
             s.most_ahead, s.most_held);
  EXPECT_LT(s.most_ahead, 3000u);
  EXPECT_LT(s.most_held, 64u);
  EXPECT_GT(s.most_ahead, 64u);  // beyond the machine's 64 look-ahead blocks: the pass needs more
}

TEST(Planner, AShortBufferPlansAsIfTheMotionStoppedAfterIt) {
  // 66 segments ahead at most (the machine's 64 look-ahead blocks and 2): on the dense path the
  // backward pass from rest does not meet a bound within them, so the planner slows down for
  // a stop that does not come, and still keeps every axis within its limits.
  const kin::Machine m = machine();
  const test::Resolved r = test::run(dense_program(3000));
  ASSERT_TRUE(r.ok()) << r.messages();
  PlannerOptions short_buffer;
  short_buffer.max_ahead = 0;
  const Streamed full = stream(r, m, {}), cut = stream(r, m, short_buffer);
  EXPECT_LE(cut.most_ahead, 66u + 1);
  EXPECT_GT(cut.samples.size(), full.samples.size() + 100);  // slower
  PathBuilder source(r.parsed.program, r.tp(), m);
  auto planner = repaired_plan(source, m, short_buffer);
  ASSERT_TRUE(planner);
  Interpolator ip(m, *planner);
  expect_within_limits(m, ip, "short buffer");
}

}  // namespace
}  // namespace ndcomp::pred
