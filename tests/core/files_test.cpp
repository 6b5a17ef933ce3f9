#include "ndcomp/core/files.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace ndcomp {
namespace {

namespace fs = std::filesystem;

class FilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ndcomp_files_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::size_t entries() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
  }
  fs::path dir_;
};

TEST_F(FilesTest, ReadsAtMostTheBound) {
  // /dev/zero never ends: it grew to bad_alloc once.
  auto r = read_file("/dev/zero", 1000);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), "/dev/zero: error: larger than the 1000 bytes an input may have");
  const std::string path = (dir_ / "big.nc").string();
  std::ofstream(path) << std::string(1001, 'x');
  EXPECT_FALSE(read_file(path, 1000));
  EXPECT_TRUE(read_file(path, 1001));
  EXPECT_EQ(kMaxInputBytes, std::size_t{1} << 30);
}

TEST_F(FilesTest, AnOutputNameOfTheLongestLengthIsWritten) {
  // Its temporary ".NAME.ndcomp-PID-XXXXXX" would pass the 255 bytes a name may have.
  const std::string path = (dir_ / (std::string(251, 'a') + ".nc")).string();
  ASSERT_TRUE(write_file_atomically(path, "G0 X1\n")) << "255-byte name";
  EXPECT_EQ(*read_file(path), "G0 X1\n");
  EXPECT_EQ(entries(), 1u);
}

TEST_F(FilesTest, TemporariesThatAKilledRunLeftAreRemoved) {
  // A process that has ended (a run killed by SIGKILL leaves its temporary) and this one.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);
  const fs::path stale = dir_ / (".out.nc.ndcomp-" + std::to_string(child) + "-AbCdEf");
  const fs::path live = dir_ / (".out.nc.ndcomp-" + std::to_string(::getpid()) + "-AbCdEf");
  const fs::path other = dir_ / (".other.nc.ndcomp-" + std::to_string(child) + "-AbCdEf");
  for (const fs::path& p : {stale, live, other}) std::ofstream(p) << "part";
  ASSERT_TRUE(write_file_atomically((dir_ / "out.nc").string(), "G0 X1\n"));
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));   // its process runs: not stale
  EXPECT_TRUE(fs::exists(other));  // another output's
}

TEST_F(FilesTest, WritesAndReadsBack) {
  const std::string path = (dir_ / "out.nc").string();
  ASSERT_TRUE(write_file_atomically(path, "G0 X1\n"));
  EXPECT_EQ(*read_file(path), "G0 X1\n");
  EXPECT_EQ(entries(), 1u);  // no temporary file left
}

TEST_F(FilesTest, RefusesToOverwriteTheInput) {
  const std::string path = (dir_ / "in.nc").string();
  std::ofstream(path) << "original";
  auto r = write_file_atomically(path, "new", {false, {path}});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("would overwrite the input"), std::string::npos);
  EXPECT_EQ(*read_file(path), "original");
  ASSERT_TRUE(write_file_atomically(path, "new", {true, {path}}));
  EXPECT_EQ(*read_file(path), "new");
}

TEST_F(FilesTest, MissingDirectoryIsAClearErrorAndLeavesNothing) {
  auto r = write_file_atomically((dir_ / "no" / "such" / "out.nc").string(), "x");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("cannot create output"), std::string::npos);
  EXPECT_EQ(entries(), 0u);
}

TEST_F(FilesTest, FullDeviceIsAClearErrorAndStaysADevice) {
  // /dev/full fails every write with ENOSPC. The device must not be replaced by a file (as
  // root, a rename over it would succeed).
  auto r = write_file_atomically("/dev/full", "G0 X1\n");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), "/dev/full: error: cannot write output: No space left on device");
  EXPECT_TRUE(fs::is_character_file("/dev/full"));
  EXPECT_TRUE(write_file_atomically("/dev/null", "x"));
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

TEST_F(FilesTest, ReadErrorsNameThePath) {
  auto r = read_file((dir_ / "missing.nc").string());
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("missing.nc: error: cannot open"), std::string::npos);
  auto d = read_file(dir_.string());
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().find("is a directory"), std::string::npos);
}

}  // namespace
}  // namespace ndcomp
