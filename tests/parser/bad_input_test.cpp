// Bad programs in tests/data/bad: each starts with `; error: line:column: message`, the first
// diagnostic that reading it must give (column 0: the message names no column).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <regex>

#include "test_support.hpp"

namespace ndcomp {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> bad_programs() {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(test::data_dir() / "bad")) {
    if (e.path().extension() == ".nc") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

class BadProgram : public ::testing::TestWithParam<fs::path> {};

TEST_P(BadProgram, GivesItsDocumentedDiagnostic) {
  const fs::path& file = GetParam();
  const std::string text = test::slurp(file);
  static const std::regex header(R"(^; error: (\d+):(\d+): (.*))");
  std::smatch m;
  const std::string first_line = text.substr(0, text.find('\n'));
  ASSERT_TRUE(std::regex_match(first_line, m, header)) << file << " lacks its '; error:' line";
  const std::string name = file.filename().string();
  const std::string expected =
      m[2] == "0" ? fmt::format("{}:{}: error: {}", name, m[1].str(), m[3].str())
                  : fmt::format("{}:{}:{}: error: {}", name, m[1].str(), m[2].str(), m[3].str());
  const test::Resolved r = test::run(text, {}, name);
  ASSERT_FALSE(r.ok()) << name << " was accepted";
  const std::string all = r.messages();
  EXPECT_EQ(all.substr(0, all.find('\n')), expected);
}

INSTANTIATE_TEST_SUITE_P(Folder, BadProgram, ::testing::ValuesIn(bad_programs()),
                         [](const auto& param_info) { return param_info.param.stem().string(); });

TEST(BadPrograms, CatalogueIsComplete) { EXPECT_GE(bad_programs().size(), 30u); }

}  // namespace
}  // namespace ndcomp
