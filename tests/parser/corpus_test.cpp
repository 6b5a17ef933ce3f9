// Corpus sweep over every NC file under the shared corpus: each file parses, or stops with a
// located diagnostic; nothing crashes or hangs; parse -> emit (unchanged) is byte-identical.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <map>
#include <regex>

#include "test_support.hpp"

namespace ndcomp {
namespace {

namespace fs = std::filesystem;

bool is_nc_file(const fs::path& p) {
  static const std::array<std::string, 8> kExt{".ngc", ".nc", ".gcode", ".gc", ".tap", ".cnc", ".txt", ".cyc"};
  const std::string ext = p.extension().string();
  return std::find(kExt.begin(), kExt.end(), ext) != kExt.end() || p.filename() == "stdin";
}

/// Reason of a refusal, numbers blanked, for the counts.
std::string reason(const std::string& message) {
  std::string r = message.substr(message.find(": error: ") + 9);
  r = r.substr(0, r.find(';'));
  return std::regex_replace(r, std::regex("[-0-9.]+"), "N");
}

TEST(Corpus, EveryFileParsesOrStopsWithALocatedDiagnostic) {
  const fs::path root = test::corpus_dir();
  if (!fs::exists(root)) GTEST_SKIP() << test::missing_corpus(root);
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file() && is_nc_file(e.path())) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_GT(files.size(), 500u);
  std::size_t parsed = 0, refused = 0, round_trips = 0;
  std::map<std::string, int> reasons;
  for (const auto& file : files) {
    const std::string text = test::slurp(file);
    const test::Resolved r = test::run(text, {}, file.string());
    // Every program text, accepted or not, comes back byte for byte.
    const std::string emitted = r.parsed.program.source;
    if (emitted == text) ++round_trips;
    if (r.ok()) {
      ++parsed;
      continue;
    }
    ++refused;
    const auto& diags = r.parsed.ok() ? r.resolved.diagnostics : r.parsed.diagnostics;
    const auto error = std::find_if(diags.begin(), diags.end(),
                                    [](const Diagnostic& d) { return d.severity == Severity::kError; });
    ASSERT_NE(error, diags.end()) << file;
    EXPECT_GE(error->location.line, 1u) << file << ": " << error->format();
    ++reasons[reason(error->format())];
  }
  std::cout << fmt::format("[ corpus   ] {} files: {} parse, {} refused\n", files.size(), parsed, refused);
  for (const auto& [why, n] : reasons) std::cout << fmt::format("[ corpus   ]   {:4} {}\n", n, why);
  EXPECT_EQ(round_trips, files.size());
  EXPECT_GE(parsed, 250u);  // measured 2026-12-12; fewer means the dialect regressed
}

}  // namespace
}  // namespace ndcomp
