#include "ndcomp/core/diagnostic.hpp"

#include <gtest/gtest.h>

#include "ndcomp/core/expected.hpp"

namespace ndcomp {
namespace {

TEST(Diagnostic, GccFormat) {
  EXPECT_EQ((Diagnostic{Severity::kError, "a.nc", {12, 7}, "bad"}).format(), "a.nc:12:7: error: bad");
  EXPECT_EQ((Diagnostic{Severity::kWarning, "a.nc", {3, 0}, "hm"}).format(), "a.nc:3: warning: hm");
  EXPECT_EQ((Diagnostic{Severity::kError, "a.nc", {}, "io"}).format(), "a.nc: error: io");
}

TEST(Diagnostics, BoundedAndDeduplicated) {
  Diagnostics d("a.nc", 3);
  d.error({1, 1}, "x");
  d.error({1, 1}, "x");  // the same block again (a loop): recorded once
  d.error({2, 1}, "y");
  EXPECT_FALSE(d.saturated());
  d.error({3, 1}, "z");
  EXPECT_TRUE(d.saturated());
  d.error({4, 1}, "w");
  ASSERT_EQ(d.items().size(), 4u);
  EXPECT_EQ(d.items().back().message, "too many errors (3), stopping");
  EXPECT_EQ(d.error_count(), 3u);
}

TEST(Error, KeepsItsPlaceAndTakesNotesOnTheWayUp) {
  const Error plain("a.nc: error: as the reader wrote it");
  EXPECT_EQ(plain.text(), "a.nc: error: as the reader wrote it");
  EXPECT_TRUE(plain.diagnostic().file.empty());  // a message in its final form has no place of its own
  // Passed up through two callers, the second adding context.
  auto inner = []() -> Expected<int> { return Error::at("p.nc", {12, 7}, "no feed on this move"); };
  auto outer = [&]() -> Expected<double> {
    const Expected<int> r = inner();
    if (!r) return Error(r.failure()).note("while predicting iteration 3");
    return 1.0;
  };
  const Expected<double> r = outer();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.failure().diagnostic().file, "p.nc");
  EXPECT_EQ(r.failure().diagnostic().location.line, 12u);
  EXPECT_EQ(r.failure().diagnostic().location.column, 7u);
  EXPECT_EQ(r.failure().diagnostic().message, "no feed on this move");
  EXPECT_EQ(r.failure().notes(), std::vector<std::string>{"while predicting iteration 3"});
  EXPECT_EQ(r.error(), "p.nc:12:7: error: no feed on this move\nnote: while predicting iteration 3");
  const Expected<void> done = Error::at("m.toml", {3, 0}, "bad key");
  EXPECT_EQ(done.error(), "m.toml:3: error: bad key");
}

}  // namespace
}  // namespace ndcomp
