#pragma once
/// JSON text as ndcomp writes it (summaries, --json): indented by 2, one trailing newline, and
/// bytes that are not UTF-8 (a file name such as $'\xff.nc') written as U+FFFD instead of
/// throwing; JSON cannot carry them.

#include <string>

namespace ndcomp {

template <typename Json>
std::string json_text(const Json& j) {
  return j.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
}

}  // namespace ndcomp
