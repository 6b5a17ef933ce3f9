#pragma once
// Helpers shared by the test executables: data locations and whole-file reading.

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/resolve.hpp"

namespace ndcomp::test {

/// A shell command's exit code (-1: it did not exit) and its standard output.
struct ShellRun {
  int code = -1;
  std::string out;
};
inline ShellRun run_shell(const std::string& command) {
  ShellRun r;
  FILE* pipe = ::popen(command.c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, n);
  const int status = ::pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The NC corpus folder: $NDCOMP_CORPUS, else the configured default (../shared/corpus).
inline std::filesystem::path corpus_dir() {
  if (const char* env = std::getenv("NDCOMP_CORPUS")) return env;
  return NDCOMP_CORPUS_DIR;
}

/// Why a corpus test is skipped, and what to do about it.
inline std::string missing_corpus(const std::filesystem::path& path) {
  return "corpus not found at " + path.string() +
         ": set NDCOMP_CORPUS to a copy of it (README, \"Tests and the corpus\")";
}

inline std::filesystem::path data_dir() { return NDCOMP_TEST_DATA_DIR; }

struct Resolved {
  nc::ParseResult parsed;
  nc::ResolveResult resolved;
  bool ok() const { return parsed.ok() && resolved.ok(); }
  /// All diagnostics, formatted, one per line.
  std::string messages() const {
    std::string out;
    for (const auto& d : parsed.diagnostics) out += d.format() + "\n";
    for (const auto& d : resolved.diagnostics) out += d.format() + "\n";
    return out;
  }
  const nc::Toolpath& tp() const { return resolved.toolpath; }
};

inline Resolved run(const std::string& text, const nc::ResolveOptions& options = {},
                    const std::string& name = "test.nc") {
  Resolved r{nc::parse(name, text), {}};
  if (r.parsed.ok()) r.resolved = nc::resolve(r.parsed.program, options);
  return r;
}

}  // namespace ndcomp::test
