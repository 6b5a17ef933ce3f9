// `ndcomp testpiece excitation` on every shipped machine, run by the predictor: within every
// axis' limits, every axis swept, two cycles twice as long as one.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

#include "ndcomp/core/units.hpp"
#include "ndcomp/predictor/simulate.hpp"
#include "ndcomp/testpiece/testpiece.hpp"
#include "test_support.hpp"

namespace ndcomp::pred {
namespace {

TEST(Excitation, StaysWithinEveryAxisLimitAndSweepsEveryAxisOnEveryShippedMachine) {
  for (const auto& [name, text] : kin::builtin_machines()) {
    const kin::Machine m = *kin::parse_machine(name + ".toml", text).machine;
    testpiece::ExcitationOptions o;
    o.cycles = 2;
    const auto program = testpiece::excitation(m, o);
    ASSERT_TRUE(program) << name << ": " << program.error();
    const test::Resolved r = test::run(*program);
    ASSERT_TRUE(r.ok()) << name << ": " << r.messages();
    kin::JointVector lo = kin::JointVector::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    const auto summary = simulate(r.parsed.program, r.tp(), m, [&](const kin::TraceSample& s) {
      lo = lo.cwiseMin(s.command);
      hi = hi.cwiseMax(s.command);
    });
    ASSERT_TRUE(summary) << name << ": " << summary.error();
    o.cycles = 1;
    const test::Resolved once = test::run(*testpiece::excitation(m, o));
    const auto one = simulate(once.parsed.program, once.tp(), m, [](const kin::TraceSample&) {});
    ASSERT_TRUE(one) << name << ": " << one.error();
    EXPECT_NEAR(summary->duration_s, 2 * one->duration_s, 0.05 * one->duration_s) << name;
    for (int a = 0; a < kin::kAxisCount; ++a) {
      if (!m.has_axis[a]) continue;
      const kin::AxisLimits& l = m.limits[static_cast<std::size_t>(a)];
      if (!l.continuous) {
        EXPECT_GE(lo[a], l.min - 1e-9) << name << " " << kin::kAxisLetters[a];
        EXPECT_LE(hi[a], l.max + 1e-9) << name << " " << kin::kAxisLetters[a];
      }
      // Swept: at least 10 mm (5 deg) or a fifth of its range, whichever is less.
      const double least = kin::is_rotary(a) ? units::deg_to_rad(5.0) : 10.0;
      EXPECT_GE(hi[a] - lo[a], l.continuous ? least : std::min(least, 0.2 * (l.max - l.min)))
          << name << " " << kin::kAxisLetters[a];
    }
  }
}

TEST(Excitation, RefusesFewerThanOneCycleAsAContractViolation) {
  testpiece::ExcitationOptions o;
  o.cycles = 0;
  EXPECT_EQ(o.invalid(), "cycles 0 should be >= 1");
  EXPECT_THROW((void)testpiece::excitation(*kin::load_machine("ab-table").machine, o), std::invalid_argument);
}

}  // namespace
}  // namespace ndcomp::pred
