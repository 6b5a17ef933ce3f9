// Peer oracle, live: LinuxCNC's own interpreter rs274 (Debian package linuxcnc-uspace) runs every
// corpus program and every program of tests/data/rs274; where both accept a program, every move
// of ndcomp's resolver agrees with rs274's canonical calls (kind, end point, arc centre and
// turns, feed, dwell); of the programs rs274 runs, ndcomp refuses few, each with its location.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <map>

#include "canon.hpp"
#include "ndcomp/core/units.hpp"
#include "ndcomp/parser/geometry.hpp"
#include "ndcomp/parser/tool_table.hpp"
#include "test_support.hpp"

namespace ndcomp {
namespace {

namespace fs = std::filesystem;
using test::CanonMove;

std::string quoted(const fs::path& p) {
  std::string q = "'";
  for (char c : p.string()) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// rs274 as the issue runs it: block delete on, batch mode, a tool table, a fresh parameter
/// file each run (rs274 writes it back), in the program's folder (where it finds o<name> files).
struct Rs274Run {
  bool ok = false;
  std::vector<CanonMove> moves;
};
Rs274Run run_rs274(const fs::path& program, const fs::path& scratch) {
  const fs::path var = scratch / "fresh.var";
  std::ofstream(var).close();
  const std::string command = fmt::format(
      "cd {} && timeout 15 rs274 -g -b -t {} -v {} {} </dev/null 2>/dev/null", quoted(program.parent_path()),
      quoted(test::data_dir() / "rs274" / "tool.tbl"), quoted(var), quoted(program));
  const test::ShellRun r = test::run_shell(command);
  Rs274Run out;
  out.ok = r.code == 0;
  std::istringstream s(r.out);
  out.moves = test::read_canon(s);
  return out;
}

struct Comparison {
  enum class Outcome { kAgree, kDisagree, kNdcompRefuses, kRs274Refuses } outcome;
  std::string why;
};

constexpr double kTol = 1.5e-4;  // rs274 prints 4 decimals

/// The feed rs274 moves at [mm/min, or deg/min for a move of rotary axes only].
double expected_feed(const CanonMove& c, const CanonMove* previous) {
  bool linear_still = previous != nullptr && c.kind == CanonMove::Kind::kFeed, turns = false;
  for (int k = 0; k < nc::kAxisCount && linear_still; ++k) {
    const double from = nc::is_rotary(k) ? previous->end[k] : previous->end[k] * previous->mm_per_unit;
    const double to = nc::is_rotary(k) ? c.end[k] : c.end[k] * c.mm_per_unit;
    if (nc::is_rotary(k)) turns = turns || from != to;
    else linear_still = std::fabs(to - from) < 1e-9;
  }
  return linear_still && turns ? c.feed_rate : c.feed_rate * c.feed_mm_per_unit;
}

std::string compare_moves(const nc::Toolpath& tp, const std::vector<CanonMove>& canon) {
  if (tp.moves.size() != canon.size()) {
    return fmt::format("{} moves, rs274 {}", tp.moves.size(), canon.size());
  }
  for (std::size_t i = 0; i < canon.size(); ++i) {
    const nc::Move& m = tp.moves[i];
    const CanonMove& c = canon[i];
    const auto at = [&] { return fmt::format("move {} (rs274 line {})", i + 1, c.line); };
    using K = CanonMove::Kind;
    const bool arc = m.kind == nc::MoveKind::kArcCw || m.kind == nc::MoveKind::kArcCcw;
    const bool kind_ok = c.kind == K::kArc ? arc
                         : c.kind == K::kFeed ? m.kind == nc::MoveKind::kLinear
                         : c.kind == K::kDwell ? m.kind == nc::MoveKind::kDwell
                                               : m.kind == nc::MoveKind::kRapid;
    if (!kind_ok) return at() + ": another kind of move";
    if (c.kind == K::kDwell) {
      if (std::fabs(m.feed - c.dwell_s) > kTol) return fmt::format("{}: dwell {} s, rs274 {}", at(), m.feed, c.dwell_s);
      continue;
    }
    for (int k = 0; k < nc::kAxisCount; ++k) {
      const double ours = nc::is_rotary(k) ? units::rad_to_deg(m.end[k]) : m.end[k] / c.mm_per_unit;
      if (std::fabs(ours - c.end[k]) > kTol) {
        return fmt::format("{}: {} {:.6f}, rs274 {:.4f}", at(), nc::kAxisLetters[k], ours, c.end[k]);
      }
    }
    if (arc) {
      const nc::Arc& a = tp.arcs[m.arc];
      for (int k = 0; k < 3; ++k) {
        if (std::isnan(c.center[k])) continue;
        if (std::fabs(a.center[k] / c.mm_per_unit - c.center[k]) > kTol) {
          return fmt::format("{}: centre {} {:.6f}, rs274 {:.4f}", at(), "XYZ"[k], a.center[k] / c.mm_per_unit,
                             c.center[k]);
        }
      }
      const int turns = m.kind == nc::MoveKind::kArcCw ? -a.turns : a.turns;
      if (turns != c.rotation) return fmt::format("{}: {} turns, rs274 {}", at(), turns, c.rotation);
    }
    if (c.kind == K::kTraverse) continue;
    // rs274 turns G93 into a rate per minute along the move; ndcomp keeps 1/time.
    double ours = m.feed * units::kSecondsPerMinute, theirs;
    if (m.feed_mode == nc::FeedMode::kInverseTime) {
      const double length = nc::move_length_mm(tp, i);
      if (length < 1e-9) continue;  // rotary only: rs274's length is in degrees, not compared
      ours *= length;
      theirs = c.feed_rate * c.feed_mm_per_unit;
    } else if (m.feed_mode == nc::FeedMode::kPerMinute) {
      theirs = expected_feed(c, i > 0 && canon[i - 1].kind != K::kDwell ? &canon[i - 1] : nullptr);
    } else {
      continue;  // per revolution: rs274 prints no rate of its own
    }
    if (std::fabs(ours - theirs) > 1e-4 * std::fabs(theirs) + 1e-3) {
      return fmt::format("{}: feed {:.4f} /min, rs274 {:.4f}", at(), ours, theirs);
    }
  }
  return {};
}

Comparison compare(const fs::path& program, const fs::path& scratch, const nc::ResolveOptions& options) {
  const Rs274Run theirs = run_rs274(program, scratch);
  if (!theirs.ok) return {Comparison::Outcome::kRs274Refuses, {}};
  const test::Resolved ours = test::run(test::slurp(program), options, program.string());
  if (!ours.ok()) return {Comparison::Outcome::kNdcompRefuses, ours.messages()};
  const std::string why = compare_moves(ours.tp(), theirs.moves);
  return {why.empty() ? Comparison::Outcome::kAgree : Comparison::Outcome::kDisagree, why};
}

/// One program at a time: rs274 processes run side by side crash (SIGBUS, seen here).
std::vector<Comparison> compare_all(const std::vector<fs::path>& programs) {
  const fs::path scratch = fs::temp_directory_path() / fmt::format("ndcomp-rs274-{}", ::getpid());
  fs::create_directories(scratch);
  // rs274 without an INI reads its tool table in inch; ndcomp reads the same table so.
  const fs::path table = test::data_dir() / "rs274" / "tool.tbl";
  nc::ResolveOptions options;
  options.tool_table = nc::read_tool_table(table.string(), test::slurp(table), 25.4).value();
  std::vector<Comparison> results;
  for (const fs::path& program : programs) results.push_back(compare(program, scratch, options));
  fs::remove_all(scratch);
  return results;
}

bool have_rs274() { return test::run_shell("command -v rs274 >/dev/null 2>&1").code == 0; }

// Where LinuxCNC and ndcomp differ for a reason worked out by hand; each must keep differing.
const std::map<std::string, std::string> kKnownDisagreements{};

TEST(Rs274Oracle, FeaturePrograms) {
  ASSERT_TRUE(have_rs274()) << "rs274 not found: scripts/bootstrap.sh installs linuxcnc-uspace";
  std::vector<fs::path> programs;
  for (const auto& e : fs::directory_iterator(test::data_dir() / "rs274")) {
    if (e.path().extension() == ".ngc" && e.path().stem() != "oracle_helper") programs.push_back(e.path());
  }
  std::sort(programs.begin(), programs.end());
  ASSERT_GE(programs.size(), 9u);
  const auto results = compare_all(programs);
  for (std::size_t i = 0; i < programs.size(); ++i) {
    const std::string name = programs[i].filename().string();
    EXPECT_EQ(results[i].outcome, Comparison::Outcome::kAgree)
        << name << (results[i].outcome == Comparison::Outcome::kRs274Refuses ? ": rs274 refuses it" : ": ")
        << results[i].why;
  }
}

TEST(Rs274Oracle, CorpusProgramsAgreeWhereBothAccept) {
  ASSERT_TRUE(have_rs274()) << "rs274 not found: scripts/bootstrap.sh installs linuxcnc-uspace";
  const fs::path root = test::corpus_dir();
  if (!fs::exists(root)) GTEST_SKIP() << test::missing_corpus(root);
  const std::vector<fs::path> programs = test::corpus_programs();
  const auto results = compare_all(programs);
  std::size_t agree = 0, disagree = 0, refused = 0, rs274_refused = 0;
  std::map<std::string, int> reasons;
  for (std::size_t i = 0; i < programs.size(); ++i) {
    const Comparison& r = results[i];
    const std::string name = fs::relative(programs[i], root).string();
    const auto known = kKnownDisagreements.find(name);
    switch (r.outcome) {
      case Comparison::Outcome::kAgree:
        ++agree;
        EXPECT_EQ(known, kKnownDisagreements.end()) << name << " agrees now: drop its entry";
        break;
      case Comparison::Outcome::kDisagree:
        ++disagree;
        if (known == kKnownDisagreements.end()) ADD_FAILURE() << name << ": " << r.why;
        break;
      case Comparison::Outcome::kNdcompRefuses: {
        ++refused;
        // Located: file:line:column, and the first error names what is refused.
        const auto at = r.why.find(": error: ");
        const auto begin = at == std::string::npos ? 0 : r.why.rfind('\n', at) + 1;
        const std::string first = r.why.substr(begin, r.why.find('\n', begin) - begin);
        EXPECT_NE(first.find(": error: "), std::string::npos) << name;
        EXPECT_TRUE(std::regex_search(first, std::regex(R"(:\d+:\d+: error: )"))) << first;
        ++reasons[test::refusal_reason(first)];
        break;
      }
      case Comparison::Outcome::kRs274Refuses: ++rs274_refused; break;
    }
  }
  const std::size_t runs = programs.size() - rs274_refused;
  std::cout << fmt::format("[ rs274    ] {} corpus programs: rs274 runs {}; of those ndcomp agrees on {}, "
                           "disagrees on {}, refuses {} ({:.1f} %)\n",
                           programs.size(), runs, agree, disagree, refused,
                           100.0 * static_cast<double>(refused) / static_cast<double>(runs));
  for (const auto& [why, n] : reasons) std::cout << fmt::format("[ rs274    ]   {:4} {}\n", n, why);
  EXPECT_GT(runs, 400u);
  // Measured 2026-12-17: see the README's oracle figures; more refusals is a regression.
  EXPECT_LE(refused, runs / 10);  // the issue's bound: at most 10 % of what rs274 runs
}

}  // namespace
}  // namespace ndcomp
