#pragma once
/// Small text helpers shared by the writers.

#include <fmt/format.h>

#include <iterator>
#include <string>

namespace ndcomp {

/// Appends a formatted string to `out` (fmt::format_to into a std::string).
template <typename... T>
void append_format(std::string& out, fmt::format_string<T...> format, T&&... args) {
  fmt::format_to(std::back_inserter(out), format, std::forward<T>(args)...);
}

}  // namespace ndcomp
