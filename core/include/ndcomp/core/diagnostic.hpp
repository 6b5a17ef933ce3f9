#pragma once
/// Diagnostics in GCC format: `file:line:column: error: message`.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ndcomp {

/// 1-based position in a text file; column counts bytes. 0 means "unknown".
struct SourceLocation {
  std::uint32_t line = 0;
  std::uint32_t column = 0;
};

enum class Severity { kError, kWarning, kNote };

struct Diagnostic {
  Severity severity = Severity::kError;
  std::string file;
  SourceLocation location;
  std::string message;

  /// `file:line:column: error: message` (line/column omitted when unknown).
  [[nodiscard]] std::string format() const;
};

/// Each diagnostic formatted, one per line (no line end after the last).
std::string format_all(const std::vector<Diagnostic>& diagnostics);

/// Collects diagnostics up to a bound on errors, after which it records one final error and
/// refuses further ones (CAMotics `maxErrors`): a broken file must not produce a flood. A
/// diagnostic identical to an earlier one (a block executed again by a subprogram loop) is
/// recorded once.
class Diagnostics {
 public:
  explicit Diagnostics(std::string file, std::size_t max_errors = 20)
      : file_(std::move(file)), max_errors_(max_errors) {}

  void error(SourceLocation at, std::string message) { error(file_, at, std::move(message)); }
  void warning(SourceLocation at, std::string message) { warning(file_, at, std::move(message)); }
  /// In another file than the one the collection is for (a subroutine file the program calls).
  void error(const std::string& file, SourceLocation at, std::string message);
  void warning(const std::string& file, SourceLocation at, std::string message);

  [[nodiscard]] std::size_t error_count() const { return errors_; }
  [[nodiscard]] bool has_errors() const { return errors_ > 0; }
  /// True once max_errors is reached: callers stop working on the input.
  [[nodiscard]] bool saturated() const { return errors_ >= max_errors_; }
  [[nodiscard]] const std::vector<Diagnostic>& items() const { return items_; }

 private:
  [[nodiscard]] bool seen(const std::string& file, SourceLocation at, const std::string& message) const;

  std::string file_;
  std::size_t max_errors_;
  std::size_t errors_ = 0;
  std::vector<Diagnostic> items_;
};

}  // namespace ndcomp
