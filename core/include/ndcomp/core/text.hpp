#pragma once
/// Small text helpers shared by the writers.

#include <fmt/format.h>

#include <array>
#include <charconv>
#include <cmath>
#include <iterator>
#include <string>
#include <string_view>

namespace ndcomp {

/// The UTF-8 byte order mark some editors put first in a text file: skipped by the readers.
inline constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";

/// Appends a formatted string to `out` (fmt::format_to into a std::string).
template <typename... T>
void append_format(std::string& out, fmt::format_string<T...> format, T&&... args) {
  fmt::format_to(std::back_inserter(out), format, std::forward<T>(args)...);
}

/// Appends `v` with `decimals` (0..9) digits after the point, rounded half away from zero;
/// never "-0.000". Integer arithmetic below 1e9 (the writers' hot path), fmt beyond.
inline void append_fixed(std::string& out, double v, int decimals) {
  static constexpr std::array<double, 10> kPow10{1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
  if (!(std::fabs(v) < 1e9)) {
    fmt::format_to(std::back_inserter(out), "{:.{}f}", v, decimals);
    return;
  }
  const long long scaled = std::llround(std::fabs(v) * kPow10[decimals]);
  if (scaled == 0) v = 0;
  std::array<char, 32> digits;
  auto* end = std::to_chars(digits.data(), digits.data() + digits.size(), scaled).ptr;
  const auto n = static_cast<int>(end - digits.data());
  if (v < 0) out += '-';
  if (n <= decimals) {  // 0.00ddd
    out += '0';
    out += '.';
    out.append(static_cast<std::size_t>(decimals - n), '0');
    out.append(digits.data(), end);
    return;
  }
  out.append(digits.data(), digits.data() + (n - decimals));
  if (decimals > 0) {
    out += '.';
    out.append(digits.data() + (n - decimals), end);
  }
}

}  // namespace ndcomp
