#include "ndcomp/core/diagnostic.hpp"

#include <fmt/format.h>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/core/options.hpp"

namespace ndcomp {

std::string Diagnostic::format() const {
  const char* kind = severity == Severity::kError ? "error" : severity == Severity::kWarning ? "warning" : "note";
  if (location.line == 0) return fmt::format("{}: {}: {}", file, kind, message);
  if (location.column == 0) return fmt::format("{}:{}: {}: {}", file, location.line, kind, message);
  return fmt::format("{}:{}:{}: {}: {}", file, location.line, location.column, kind, message);
}

std::string format_all(const std::vector<Diagnostic>& diagnostics) {
  std::string out;
  for (const Diagnostic& d : diagnostics) {
    if (!out.empty()) out += '\n';
    out += d.format();
  }
  return out;
}

bool Diagnostics::seen(const std::string& file, SourceLocation at, const std::string& message) const {
  for (const Diagnostic& d : items_) {
    if (d.location.line == at.line && d.location.column == at.column && d.message == message && d.file == file) {
      return true;
    }
  }
  return false;
}

void Diagnostics::error(const std::string& file, SourceLocation at, std::string message) {
  if (saturated() || seen(file, at, message)) return;
  ++errors_;
  items_.push_back({Severity::kError, file, at, std::move(message)});
  if (saturated()) {
    items_.push_back({Severity::kError, file, at, fmt::format("too many errors ({}), stopping", max_errors_)});
  }
}

void Diagnostics::warning(const std::string& file, SourceLocation at, std::string message) {
  if (saturated() || seen(file, at, message)) return;
  items_.push_back({Severity::kWarning, file, at, std::move(message)});
}

Error::Error(std::string message) : text_(message) { diagnostic_.message = std::move(message); }

Error Error::at(std::string file, SourceLocation where, std::string message) {
  Error e;
  e.diagnostic_ = {Severity::kError, std::move(file), where, std::move(message)};
  e.text_ = e.diagnostic_.format();
  return e;
}

Error& Error::note(std::string context) & {
  text_ += "\nnote: " + context;
  notes_.push_back(std::move(context));
  return *this;
}

std::string out_of_range(const char* field, double value, const char* range) {
  return fmt::format("{} {} should be {}", field, value, range);
}

}  // namespace ndcomp
