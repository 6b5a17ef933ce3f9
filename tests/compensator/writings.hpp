#pragma once
// One part programmed four ways (absolute or incremental, mm or inch), written by the tests
// alone, and its compensation read back: the compensator's units and modes tests.

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>

#include "ndcomp/compensator/compensate.hpp"
#include "test_support.hpp"

namespace ndcomp::comp {

/// The S-path's plunge and first 120 contour blocks, written by this test alone: absolute or
/// incremental, in mm or inch. Values are rounded first (4 decimals in mm, 5 in inch, whose
/// mm twin is exact), so that the twins are one geometry to the last digit.
struct Writing {
  bool inch = false;
  bool incremental = false;
  bool mm_of_inch = false;  ///< absolute mm with the inch program's values times 25.4
};

inline std::string written(const Writing& w) {
  std::ifstream in(std::filesystem::path(NDCOMP_SOURCE_DIR) / "examples/s-path.nc");
  std::string line, out;
  static const std::regex word("([XYZAB])(-?[0-9.]+)");
  std::map<char, double> last;  // absolute values as written
  int moves = 0;
  bool first_move = true;
  while (std::getline(in, line) && moves < 122) {
    if (line.rfind("G21", 0) == 0) {
      out += w.inch ? "G20 G90 G17 G54 G40 G49 G80\n" : line + "\n";
      continue;
    }
    if (line.rfind("%", 0) == 0) continue;  // LinuxCNC reads no "%0001"
    if (line.find("X") == std::string::npos) {
      out += line + "\n";
      continue;
    }
    ++moves;
    std::string text;
    auto at = line.cbegin();
    for (std::sregex_iterator it(line.begin(), line.end(), word), end; it != end; ++it) {
      const char letter = (*it)[1].str()[0];
      double v = std::stod((*it)[2].str());
      const bool linear = letter == 'X' || letter == 'Y' || letter == 'Z';
      int decimals = 4;
      if (linear && (w.inch || w.mm_of_inch)) {
        v = std::round(v / 25.4 * 1e5) / 1e5;
        decimals = 5;
        if (w.mm_of_inch) v *= 25.4, decimals = 6;
      } else {
        v = std::round(v * 1e4) / 1e4;
      }
      const double value = w.incremental && !first_move ? v - last[letter] : v;
      last[letter] = v;
      text.append(at, (*it)[0].first).append(fmt::format("{}{:.{}f}", letter, value, decimals));
      at = (*it)[0].second;
    }
    text.append(at, line.cend());
    // The plunge's F is in length units per minute.
    static const std::regex plunge_feed("F1000\\.0$");
    if (w.inch) text = std::regex_replace(text, plunge_feed, "F39.3701");
    if (w.mm_of_inch) text = std::regex_replace(text, plunge_feed, "F1000.0045");
    out += text + "\n";
    if (first_move && w.incremental) out += "G91\n";
    first_move = false;
  }
  // A retract along Z and a rapid home: the words a corrected last point carries over into
  // the retract, and their return after it.
  const bool inch_values = w.inch || w.mm_of_inch;
  const double z = inch_values ? -4.0 : -100.0;  // [in, mm] as written, above the part
  const int decimals = w.mm_of_inch ? 6 : w.inch ? 5 : 4;
  const double scale = w.mm_of_inch ? 25.4 : 1.0;
  auto value = [&](char letter, double target) { return w.incremental ? target - last[letter] : target; };
  out += fmt::format("G00 Z{:.{}f}\n", value('Z', z * scale), decimals);
  out += fmt::format("G00 X{:.{}f} Y{:.{}f}\n", value('X', 0), decimals, value('Y', 0), decimals);
  return out + "M30\n";
}

struct Corrected {
  Compensation c;
  std::string text;
  test::Resolved read_back;
};

/// Three iterations of the default objective, or the ND objective written whatever it does
/// to the other measures: it moves the point met at rest before the retract too (the best
/// placement's), so that the retract starts from a corrected point.
inline Corrected corrected(const std::string& text, bool nd_whatever = false, const nc::ResolveOptions& read = {}) {
  const test::Resolved original = test::run(text, read);
  EXPECT_TRUE(original.ok()) << original.messages();
  const kin::Machine m = *kin::load_machine("ab-table").machine;
  CompensateOptions o;
  o.max_iterations = 3;
  if (nd_whatever) {
    o.objective = Objective::kNd;
    o.never_worse = {1e9, 1e9, 1e9};
  }
  auto c = compensate(original.parsed.program, original.tp(), m, o);
  EXPECT_TRUE(c) << c.error();
  Corrected out{std::move(*c), {}, {}};
  out.text = corrected_text(original.parsed.program, out.c);
  out.read_back = test::run(out.text, read);
  EXPECT_TRUE(out.read_back.ok()) << out.read_back.messages();
  return out;
}

}  // namespace ndcomp::comp
