// Every command the README shows with its output is run, and its output compared with what the
// README shows, numbers included: the README cannot drift from the build.
//
// A shown command is a line `$ COMMAND` in a fenced block (a trailing `\` continues it on the
// next line); the lines after it, up to the next `$` line or the fence, are its output (stdout
// and stderr together, trailing blank lines aside), where a line `...` stands for any number of
// lines. A command whose
// shown output holds ": error: " must exit 1, any other 0. The blocks run in README order in one
// scratch folder holding copies of examples/ and machines/, with `ndcomp` (and
// build/programs/ndcomp) the binary under test and `scripts/` the repository's: files one
// command writes are there for the next, as for a reader who follows the README.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace ndcomp {
namespace {

namespace fs = std::filesystem;

struct ShownCommand {
  int line = 0;  ///< of the `$` in README.md
  std::string command;
  std::vector<std::string> output;
};

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

/// The `$` commands of every fenced block, in order; and in `unchecked` the lines of fenced
/// blocks that run ndcomp or the main job without a `$` (so shown but never checked).
std::vector<ShownCommand> shown_commands(const std::vector<std::string>& readme, std::vector<int>& unchecked) {
  std::vector<ShownCommand> commands;
  bool fenced = false, in_command = false;
  for (std::size_t i = 0; i < readme.size(); ++i) {
    const std::string& l = readme[i];
    const int number = static_cast<int>(i) + 1;
    if (l.starts_with("```")) {
      fenced = !fenced;
      in_command = false;
      continue;
    }
    if (!fenced) continue;
    if (l.starts_with("$ ")) {
      commands.push_back({number, l.substr(2), {}});
      in_command = true;
    } else if (in_command && commands.back().command.ends_with("\\")) {
      commands.back().command += "\n" + l;
    } else if (in_command) {
      commands.back().output.push_back(l);
    } else if (l.starts_with("ndcomp ") || l.starts_with("build/programs/ndcomp ") ||
               l.starts_with("scripts/main-job.sh")) {
      unchecked.push_back(number);
    }
  }
  return commands;
}

bool is_ellipsis(const std::string& l) {
  const std::size_t text = l.find_first_not_of(' ');
  return text != std::string::npos && l.substr(text) == "...";
}

/// Whether `actual` is `shown` with each `...` line standing for any run of lines.
bool matches(const std::vector<std::string>& shown, std::size_t s, const std::vector<std::string>& actual,
             std::size_t a) {
  if (s == shown.size()) return a == actual.size();
  if (is_ellipsis(shown[s])) {
    for (std::size_t skip = a; skip <= actual.size(); ++skip) {
      if (matches(shown, s + 1, actual, skip)) return true;
    }
    return false;
  }
  return a < actual.size() && shown[s] == actual[a] && matches(shown, s + 1, actual, a + 1);
}

test::ShellRun run_in(const fs::path& dir, const std::string& command) {
  const fs::path script = dir.string() + ".sh";
  {
    std::ofstream out(script);
    out << fmt::format("cd '{}'\nexport PATH='{}':\"$PATH\" NDCOMP_PREBUILT=1\nexec 2>&1\n{}\n", dir.string(),
                       (dir / "bin").string(), command);
  }
  const test::ShellRun r = test::run_shell(fmt::format("/bin/bash '{}'", script.string()));
  fs::remove(script);
  return r;
}

TEST(Readme, EveryShownCommandPrintsWhatTheReadmeShows) {
  const fs::path source(NDCOMP_SOURCE_DIR);
  const std::vector<std::string> readme = lines_of(test::slurp(source / "README.md"));
  std::vector<int> unchecked;
  const std::vector<ShownCommand> commands = shown_commands(readme, unchecked);
  EXPECT_TRUE(unchecked.empty()) << "README.md:" << (unchecked.empty() ? 0 : unchecked[0])
                                 << ": a command shown without '$ ' is never checked";
  ASSERT_GE(commands.size(), 20u);
  // The section a skipped corpus test points to (test::missing_corpus).
  EXPECT_NE(std::find(readme.begin(), readme.end(), "### Tests and the corpus"), readme.end());

  const fs::path dir = fs::temp_directory_path() / fmt::format("ndcomp_readme_test_{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir / "bin");
  fs::create_directories(dir / "build/programs");
  fs::copy(source / "examples", dir / "examples", fs::copy_options::recursive);
  fs::copy(source / "machines", dir / "machines", fs::copy_options::recursive);
  fs::create_directory_symlink(source / "scripts", dir / "scripts");
  fs::create_symlink(NDCOMP_EXE, dir / "bin/ndcomp");
  fs::create_symlink(NDCOMP_EXE, dir / "build/programs/ndcomp");

  for (const ShownCommand& c : commands) {
    SCOPED_TRACE(fmt::format("README.md:{}: $ {}", c.line, c.command));
    const test::ShellRun r = run_in(dir, c.command);
    bool shows_error = false;
    for (const std::string& l : c.output) shows_error = shows_error || l.find(": error: ") != std::string::npos;
    EXPECT_EQ(r.code, shows_error ? 1 : 0) << r.out;
    std::vector<std::string> actual = lines_of(r.out);
    while (!actual.empty() && actual.back().empty()) actual.pop_back();  // a block cannot end blank
    std::string shown;
    for (const std::string& l : c.output) shown += l + "\n";
    EXPECT_TRUE(matches(c.output, 0, actual, 0)) << "README shows:\n" << shown << "the build prints:\n" << r.out;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ndcomp
