// Peer oracle: the motion of every LinuxCNC interpreter case within ndcomp's dialect agrees
// with the canonical calls (STRAIGHT_TRAVERSE, STRAIGHT_FEED, ARC_FEED) of its `expected` file.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <regex>
#include <vector>

#include "ndcomp/core/units.hpp"
#include "ndcomp/parser/toolpath.hpp"
#include "test_support.hpp"

namespace ndcomp {
namespace {

namespace fs = std::filesystem;
using nc::AxisVector;

/// One canonical motion call with its end point (X Y Z A B C in the file's units and degrees)
/// and, for arcs, the centre.
struct CanonMove {
  std::string call;
  AxisVector end{};
  std::array<double, 3> center{};
  double scale_to_mm = 1.0;
  int line = 0;  // line in the expected file
};

std::vector<double> numbers(const std::string& args) {
  std::vector<double> v;
  std::stringstream s(args);
  std::string item;
  while (std::getline(s, item, ',')) v.push_back(std::stod(item));
  return v;
}

std::vector<CanonMove> read_expected(const fs::path& file) {
  std::vector<CanonMove> out;
  std::ifstream in(file);
  std::string line;
  double scale = 1.0;
  char plane = 'Z';  // normal of the selected plane: Z for XY, Y for XZ, X for YZ
  static const std::regex call(R"(([A-Z_]+)\((.*)\)\s*$)");
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::smatch m;
    if (!std::regex_search(line, m, call)) continue;
    const std::string name = m[1];
    const std::string args = m[2];
    if (name == "USE_LENGTH_UNITS") scale = args.find("INCHES") != std::string::npos ? 25.4 : 1.0;
    if (name == "SELECT_PLANE") {
      plane = args.find("XZ") != std::string::npos   ? 'Y'
              : args.find("YZ") != std::string::npos ? 'X'
                                                     : 'Z';
    }
    if (name != "STRAIGHT_TRAVERSE" && name != "STRAIGHT_FEED" && name != "ARC_FEED") continue;
    const std::vector<double> v = numbers(args);
    CanonMove c;
    c.call = name;
    c.scale_to_mm = scale;
    c.line = number;
    if (name == "ARC_FEED") {
      // first_end, second_end, first_centre, second_centre, rotation, axis_end, a, b, c
      int first = 0, second = 1, third = 2;
      if (plane == 'Y') first = 2, second = 0, third = 1;
      if (plane == 'X') first = 1, second = 2, third = 0;
      c.end[first] = v.at(0);
      c.end[second] = v.at(1);
      c.end[third] = v.at(5);
      c.center[first] = v.at(2);
      c.center[second] = v.at(3);
      c.center[third] = std::nan("");
      for (int k = 0; k < 3; ++k) c.end[3 + k] = v.at(6 + k);
    } else {
      for (int k = 0; k < 6; ++k) c.end[k] = v.at(k);
    }
    out.push_back(c);
  }
  return out;
}

struct CaseResult {
  bool compared = false;
  bool agrees = false;
  std::string why;
};

CaseResult compare_case(const fs::path& dir) {
  CaseResult r;
  fs::path program = dir / "test.ngc";  // the program test.sh runs, where there are several
  if (!fs::exists(program)) {
    program.clear();
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.path().extension() != ".ngc") continue;
      if (!program.empty()) {
        r.why = "several programs";
        return r;
      }
      program = e.path();
    }
  }
  if (program.empty()) {
    r.why = "no program";
    return r;
  }
  const test::Resolved res = test::run(test::slurp(program), {}, program.string());
  if (!res.ok()) {
    const std::string m = res.messages();
    r.why = "refused: " + m.substr(0, m.find('\n'));
    return r;
  }
  const auto expected = read_expected(dir / "expected");
  r.compared = true;
  std::vector<const nc::Move*> moves;
  for (const auto& m : res.tp().moves) {
    if (m.kind != nc::MoveKind::kDwell) moves.push_back(&m);
  }
  if (moves.size() != expected.size()) {
    r.why = fmt::format("{} moves, expected file has {}", moves.size(), expected.size());
    return r;
  }
  constexpr double kTol = 1e-4;  // in the expected file's units, as the issue asks
  for (std::size_t i = 0; i < moves.size(); ++i) {
    const nc::Move& m = *moves[i];
    const CanonMove& c = expected[i];
    const bool arc = m.kind == nc::MoveKind::kArcCw || m.kind == nc::MoveKind::kArcCcw;
    const bool kind_ok = c.call == "ARC_FEED" ? arc
                         : c.call == "STRAIGHT_FEED" ? m.kind == nc::MoveKind::kLinear
                                                     : m.kind == nc::MoveKind::kRapid;
    if (!kind_ok) {
      r.why = fmt::format("move {} (expected line {}): kind differs from {}", i + 1, c.line, c.call);
      return r;
    }
    for (int k = 0; k < nc::kAxisCount; ++k) {
      const double ours = nc::is_rotary(k) ? units::rad_to_deg(m.end[k]) : m.end[k] / c.scale_to_mm;
      if (std::fabs(ours - c.end[k]) > kTol) {
        r.why = fmt::format("move {} (expected line {}): {} = {:.6f}, expected {:.4f}", i + 1,
                            c.line, nc::kAxisLetters[k], ours, c.end[k]);
        return r;
      }
    }
    if (arc) {
      const auto& center = res.tp().arcs[m.arc].center;
      for (int k = 0; k < 3; ++k) {
        if (std::isnan(c.center[k])) continue;
        if (std::fabs(center[k] / c.scale_to_mm - c.center[k]) > kTol) {
          r.why = fmt::format("move {} (expected line {}): centre {} = {:.6f}, expected {:.4f}",
                              i + 1, c.line, "XYZ"[k], center[k] / c.scale_to_mm, c.center[k]);
          return r;
        }
      }
    }
  }
  r.agrees = true;
  return r;
}

// Cases where LinuxCNC and ndcomp differ for a reason worked out by hand. Each must keep
// differing (else the entry is stale); any other disagreement fails the test.
const std::map<std::string, std::string> kKnownDisagreements{
    {"m98m99/05-M98-loops",
     "G91 G99 G81 in a sub repeated by M98 L: LinuxCNC takes each repetition's incremental R "
     "plane from the height before the first call (0.25 in) although its own canonical calls "
     "left the tool at R (0.5 in); ndcomp takes the increment from where the tool is, as the "
     "G91 rule says"},
};

TEST(LinuxCncOracle, MotionAgreesWithExpectedCanonCalls) {
  const fs::path interp = test::corpus_dir() / "linuxcnc-tests" / "interp";
  if (!fs::exists(interp)) GTEST_SKIP() << test::missing_corpus(interp);
  std::vector<fs::path> cases;
  for (const auto& e : fs::recursive_directory_iterator(interp)) {
    if (e.is_regular_file() && e.path().filename() == "expected") cases.push_back(e.path().parent_path());
  }
  std::sort(cases.begin(), cases.end());
  int compared = 0, agreed = 0;
  std::map<std::string, int> refused;
  for (const auto& dir : cases) {
    const CaseResult r = compare_case(dir);
    const std::string name = fs::relative(dir, interp).string();
    if (!r.compared) {
      std::string reason = r.why;
      const auto colon = reason.find(": error: ");
      if (colon != std::string::npos) reason = reason.substr(colon + 9);
      ++refused[std::regex_replace(reason.substr(0, reason.find(';')), std::regex("[0-9.]+"), "N")];
      continue;
    }
    ++compared;
    const auto known = kKnownDisagreements.find(name);
    if (r.agrees) {
      ++agreed;
      EXPECT_EQ(known, kKnownDisagreements.end()) << name << " agrees now: drop its entry";
    } else if (known != kKnownDisagreements.end()) {
      std::cout << fmt::format("[ oracle   ] known disagreement {}: {} ({})\n", name, r.why, known->second);
    } else {
      ADD_FAILURE() << name << ": " << r.why;
    }
  }
  std::cout << fmt::format("[ oracle   ] {} LinuxCNC interp cases: {} compared, {} agree\n",
                           cases.size(), compared, agreed);
  for (const auto& [reason, n] : refused) {
    std::cout << fmt::format("[ oracle   ]   not compared ({}): {}\n", n, reason);
  }
  // Measured: see the README's oracle figures; fewer means a regression in the dialect.
  EXPECT_GE(compared, 15);
}

}  // namespace
}  // namespace ndcomp
