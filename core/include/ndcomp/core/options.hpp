#pragma once
/// Options that check themselves: each options struct's `invalid()` gives nothing, or one
/// sentence naming the field and its value. The library's entry points refuse such options (a
/// contract violation: an exception), and the CLI checks every option's value with the same
/// function (cli::checked_by), so that a range is written once.

#include <optional>
#include <stdexcept>
#include <string>

namespace ndcomp {

/// Throws std::invalid_argument("<name>: <why>") where options.invalid() says why.
template <class Options>
void require_valid(const Options& options, const char* name) {
  if (const std::optional<std::string> why = options.invalid()) {
    throw std::invalid_argument(std::string(name) + ": " + *why);
  }
}

/// The sentence for a field outside its range: "<field> <value> should be <range>".
std::string out_of_range(const char* field, double value, const char* range);

}  // namespace ndcomp
