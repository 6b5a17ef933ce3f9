// The machine in the loop: a log checked against the program it is said to be of, its feed rows
// found without the log saying which block each row is of (judged against the simulator's own
// rapid flags), the lag of the actual position behind the command, and one step from a log.
#include "ndcomp/compensator/measured.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>

#include "ndcomp/compensator/compensate.hpp"
#include "ndcomp/estimator/estimate.hpp"
#include "ndcomp/predictor/path.hpp"
#include "ndcomp/predictor/simulate.hpp"
#include "test_support.hpp"

namespace ndcomp::comp {
namespace {

constexpr const char* kSquare =
    "G21 G90 G17\nG0 X0 Y0 Z5\nG1 Z0 F500\nG1 X20 F1500\nG1 Y20\nG1 X0\nG1 Y0\nG0 Z5\nG0 X40\nG1 Z0 F500\nG1 X60 "
    "F1500\nG0 Z5\nM30\n";

const kin::Machine& machine() {
  static const kin::Machine m = *kin::load_machine("ab-table").machine;
  return m;
}

/// The trace `simulate` writes of `text` on the machine: every column, and each row's rapid flag.
struct Simulated {
  std::string csv;
  std::vector<bool> rapid;
};
Simulated simulated(const std::string& text) {
  const test::Resolved r = test::run(text);
  EXPECT_TRUE(r.ok()) << r.messages();
  kin::TraceWriter w(machine());
  Simulated out;
  const auto summary = pred::simulate(r.parsed.program, r.tp(), machine(), [&](const kin::TraceSample& s) {
    w.add(s);
    out.rapid.push_back(s.rapid);
  });
  EXPECT_TRUE(summary);
  out.csv = w.text();
  return out;
}

std::vector<std::vector<std::string>> cells_of(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(csv);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> row;
    std::istringstream cells(line);
    for (std::string c; std::getline(cells, c, ',');) row.push_back(c);
    rows.push_back(row);
  }
  return rows;
}

/// A controller's log of a trace: t and the axes' _cmd and _act columns only, t scaled, and
/// one row left out (0: none).
std::string log_of(const std::string& csv, double t_scale = 1, std::size_t drop_row = 0) {
  const auto rows = cells_of(csv);
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < rows[0].size(); ++i) {
    const std::string& h = rows[0][i];
    if (h == "t" || (h.size() == 5 && std::string("XYZAB").find(h[0]) != std::string::npos && h[1] == '_'))
      keep.push_back(i);
  }
  std::string out;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (r > 0 && r == drop_row) continue;
    std::string line;
    for (const std::size_t i : keep) {
      const std::string& v = rows[r][i];
      line +=
          (line.empty() ? "" : ",") + (r > 0 && rows[0][i] == "t" ? fmt::format("{:.6f}", t_scale * std::stod(v)) : v);
    }
    out += line + "\n";
  }
  return out;
}

/// The trace with its actual columns `rows` rows late (the first rows hold the first actual).
std::string actual_late(const std::string& csv, std::size_t late) {
  const auto rows = cells_of(csv);
  std::string out;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    std::string line;
    for (std::size_t i = 0; i < rows[r].size(); ++i) {
      const std::size_t from =
          r > 0 && rows[0][i].ends_with("_act") ? std::max<std::size_t>(1, r > late ? r - late : 1) : r;
      line += (i ? "," : "") + rows[from][i];
    }
    out += line + "\n";
  }
  return out;
}

Expected<MeasuredRun> measured(const std::string& log, const std::string& program = kSquare,
                               const LogCheck& check = {}) {
  const test::Resolved r = test::run(program);
  EXPECT_TRUE(r.ok()) << r.messages();
  auto trace = kin::read_trace("log.csv", log, {});
  if (!trace) return trace.failure();
  return measured_run(*trace, machine(), r.parsed.program, r.tp(), check);
}

TEST(LagOf, FindsAShiftBetweenWholePeriods) {
  // later(t) = earlier(t - 7.3 dt) on a smooth curve: the parabola through the least squares'
  // three shifts around 7 puts it within a hundredth of a period.
  constexpr double kDt = 0.001;
  std::vector<est::Vec3> earlier, later;
  auto curve = [](double t) { return est::Vec3(10 * std::sin(3 * t), 5 * std::cos(2 * t), t); };
  for (int i = 0; i < 3000; ++i) {
    earlier.push_back(curve(i * kDt));
    later.push_back(curve((i - 7.3) * kDt));
  }
  EXPECT_NEAR(lag_of(earlier, later, kDt, 0.05), 7.3 * kDt, 0.01 * kDt);
  EXPECT_NEAR(lag_of(earlier, earlier, kDt, 0.05), 0.0, 1e-15);
  // Two stretches 40 mm apart (the samples of a rapid between left out): no pair spans the jump,
  // which would otherwise outweigh the shift.
  for (int i = 0; i < 3000; ++i) {
    earlier.push_back(curve(i * kDt) + est::Vec3(40, 0, 0));
    later.push_back(curve((i - 7.3) * kDt) + est::Vec3(40, 0, 0));
  }
  EXPECT_NEAR(lag_of(earlier, later, kDt, 0.05), 7.3 * kDt, 0.01 * kDt);
}

TEST(MeasuredRun, FindsTheFeedRowsOfALogWithoutBlockColumns) {
  const Simulated s = simulated(kSquare);
  const auto run = measured(log_of(s.csv));
  ASSERT_TRUE(run) << run.error();
  std::size_t feed = 0;
  for (const bool r : s.rapid) feed += r ? 0 : 1;
  EXPECT_EQ(run->rows, s.rapid.size());
  // Against the simulator's own flags: the same rows, but for some where a rapid meets a feed
  // move. There the flags follow the blocks, and the command lags them by the interpolator's
  // filters (16 + 16 ms): a rapid's command is still at rest at its end where the feed block
  // has begun, and a feed block's flag is still up where the command moves on the rapid after
  // it, and the other way round. The walk goes by the command: every row it differs on lies
  // within 40 rows of a change of the flags.
  std::vector<std::size_t> changes;
  for (std::size_t r = 1; r < s.rapid.size(); ++r) {
    if (s.rapid[r] != s.rapid[r - 1]) changes.push_back(r);
  }
  std::size_t differ = 0;
  for (std::size_t r = 0, k = 0; r < s.rapid.size(); ++r) {
    const bool walked = k < run->feed_rows.size() && run->feed_rows[k] == r;
    k += walked ? 1 : 0;
    if (walked == !s.rapid[r]) continue;
    ++differ;
    const bool near =
        std::any_of(changes.begin(), changes.end(), [&](std::size_t c) { return r + 40 >= c && r <= c + 40; });
    EXPECT_TRUE(near) << r;
  }
  EXPECT_LT(differ, changes.size() * 40);
  EXPECT_LT(differ, feed / 50);
  EXPECT_GE(run->coverage, 0.99);
  EXPECT_LT(run->command_offset_mm, 1e-3);
  EXPECT_NEAR(run->period_s, machine().interpolator.period_s, 1e-9);
  // The same rows by the trace's own rapid column.
  const auto marked = measured(s.csv);
  ASSERT_TRUE(marked) << marked.error();
  EXPECT_EQ(marked->samples.actual.size(), feed);
}

TEST(MeasuredRun, RefusesALogOfAnotherProgram) {
  const Simulated other = simulated(
      "G21 G90 G17\nG0 X0 Y1 Z5\nG1 Z0 F500\nG1 X20 F1500\nG1 Y21\nG1 X0\nG1 Y1\nG0 Z5\nG0 X40\nG1 Z0 F500\nG1 X60 "
      "F1500\nG0 Z5\nM30\n");
  const auto run = measured(log_of(other.csv));
  ASSERT_FALSE(run);
  EXPECT_NE(run.error().find("a log of another program?"), std::string::npos) << run.error();
  // With block columns: the first feed row off the path is named by its line.
  const auto marked = measured(other.csv);
  ASSERT_FALSE(marked);
  EXPECT_NE(marked.error().find("the log's command tool tip is 1.000000 mm from the path"), std::string::npos)
      << marked.error();
}

TEST(MeasuredRun, RefusesRowsNotEvenlySpacedOrAtAnotherPeriod) {
  const Simulated s = simulated(kSquare);
  const auto gap = measured(log_of(s.csv, 1, 500));  // the 500th sample left out: line 501 comes 2 ms after 500
  ASSERT_FALSE(gap);
  EXPECT_NE(
      gap.error().find("log.csv:501: error: the log's rows are not evenly spaced: t 0.498 -> 0.5 s is 0.002 s where "
                       "the log's period is 0.001 s"),
      std::string::npos)
      << gap.error();
  const auto slow = measured(log_of(s.csv, 2));
  ASSERT_FALSE(slow);
  EXPECT_NE(slow.error().find("the log's period 0.002 s is neither machine ab-table's interpolation period 0.001 s"),
            std::string::npos)
      << slow.error();
}

TEST(MeasuredRun, MeasuresADelayOfTheActualPositionsAndRefusesAShiftedLog) {
  const Simulated s = simulated(kSquare);
  const auto prompt = measured(log_of(s.csv));
  ASSERT_TRUE(prompt) << prompt.error();
  // The actual columns 8 rows (8 ms) later than the command: the lag grows by 8 ms.
  const std::string delayed = log_of(actual_late(s.csv, 8));
  const auto delay = measured(delayed);
  ASSERT_TRUE(delay) << delay.error();
  EXPECT_NEAR(delay->lag_s - prompt->lag_s, 0.008, 0.0015);
  LogCheck strict;
  strict.max_lag_s = 0.005;
  const auto shifted = measured(delayed, kSquare, strict);
  ASSERT_FALSE(shifted);
  EXPECT_NE(shifted.error().find("are shifted against the command"), std::string::npos) << shifted.error();
}

}  // namespace
}  // namespace ndcomp::comp
