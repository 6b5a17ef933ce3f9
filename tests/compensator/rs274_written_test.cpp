// The corrected program in inch and increments, run by LinuxCNC's own interpreter rs274 (a live
// peer that shares nothing with ndcomp): its moves are the ones the compensator predicted and
// measured, so the words were written in the block's units and distance mode.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "rs274.hpp"
#include "writings.hpp"

namespace ndcomp::comp {
namespace {

namespace fs = std::filesystem;

TEST(CompensateRs274, CorrectedInchAndIncrementalProgramsRunAsPredicted) {
  if (!test::have_rs274()) GTEST_SKIP() << "rs274 not installed (Debian package linuxcnc-uspace)";
  const fs::path scratch = fs::temp_directory_path() / fmt::format("ndcomp-written-{}", ::getpid());
  fs::create_directories(scratch);
  const struct {
    const char* name;
    Writing writing;
  } cases[] = {{"g91", {false, true, false}}, {"g20", {true, false, false}}, {"g20-g91", {true, true, false}}};
  for (const auto& k : cases) {
    SCOPED_TRACE(k.name);
    const Corrected c = corrected(written(k.writing), true);
    ASSERT_GT(c.c.best, 0u);
    const fs::path file = scratch / fmt::format("{}.ngc", k.name);
    std::ofstream(file) << c.text;
    const test::Rs274Run theirs = test::run_rs274(file, scratch);
    ASSERT_TRUE(theirs.ok);
    EXPECT_EQ(test::compare_moves(c.c.toolpath, theirs.moves), "");
  }
  fs::remove_all(scratch);
}

}  // namespace
}  // namespace ndcomp::comp
