#include "ndcomp/core/diagnostic.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace ndcomp
