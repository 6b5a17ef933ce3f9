// compensate's summary JSON as the report reads it: bounded, parsed, and checked key by key.
#include <fmt/format.h>

#include <algorithm>

#include "ndcomp/report/report.hpp"

namespace ndcomp::report {
namespace {

/// The line and column of a byte of the text (a summary is at most an input's size: 32-bit).
SourceLocation where(std::string_view text, std::size_t byte) {
  const std::string_view before = text.substr(0, std::min(byte, text.size()));
  return {static_cast<std::uint32_t>(std::count(before.begin(), before.end(), '\n') + 1),
          static_cast<std::uint32_t>(before.size() - (before.rfind('\n') + 1) + 1)};  // npos + 1 is 0
}

/// The byte where the nesting first exceeds `limit`, outside strings; npos where it never does.
std::size_t too_deep(std::string_view text, int limit) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > limit) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return std::string_view::npos;
}

/// What a value is, for a message: whole numbers and strings as written, else their type.
std::string type_of(const nlohmann::json& j) {
  if (j.is_number_integer()) return j.dump();
  if (j.is_string()) return fmt::format("string {}", j.dump());
  return j.type_name();
}

/// The shape of the keys the page reads; the first mismatch by its path.
std::optional<std::string> shape_error(const nlohmann::json& s) {
  if (!s.is_object() || !s.contains("iterations") || !s["iterations"].is_array()) {
    return "not the summary of ndcomp compensate (no \"iterations\" list)";
  }
  const nlohmann::json& iterations = s["iterations"];
  for (const char* key : {"points", "inserted", "best"}) {
    if (!s.contains(key) || !s[key].is_number_unsigned()) {
      return fmt::format("{}: expected a whole number >= 0, got {}", key,
                         s.contains(key) ? type_of(s[key]) : "nothing");
    }
  }
  if (s["best"].get<std::size_t>() >= iterations.size()) {
    return fmt::format("best: {} is not an iteration (there are {})", s["best"].dump(), iterations.size());
  }
  for (std::size_t k = 0; k < iterations.size(); ++k) {
    const nlohmann::json& i = iterations[k];
    if (!i.is_object()) return fmt::format("iterations[{}]: expected an object, got {}", k, type_of(i));
    if (i.contains("not_predicted") && !i["not_predicted"].is_null()) {
      if (!i["not_predicted"].is_string()) {
        return fmt::format("iterations[{}].not_predicted: expected null or a string, got {}", k,
                           type_of(i["not_predicted"]));
      }
      continue;  // no figures: the run could not be predicted
    }
    for (const char* key : {"nd_max_mm", "nd_rms_mm", "classic_max_mm", "form_error_mm"}) {
      if (!i.contains(key) || !i[key].is_number()) {
        return fmt::format("iterations[{}].{}: expected a number, got {}", k, key,
                           i.contains(key) ? type_of(i[key]) : "nothing");
      }
    }
  }
  return std::nullopt;
}

}  // namespace

Expected<nlohmann::json> read_compensation_summary(const std::string& file, std::string_view text) {
  if (const std::size_t deep = too_deep(text, kMaxSummaryDepth); deep != std::string_view::npos) {
    return Error::at(file, where(text, deep), fmt::format("JSON nested deeper than {} levels", kMaxSummaryDepth));
  }
  nlohmann::json summary;
  try {
    summary = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    return Error::at(file, where(text, e.byte > 0 ? e.byte - 1 : 0),  // nlohmann counts bytes from 1
                     fmt::format("not JSON: {}", e.what()));
  } catch (const nlohmann::json::exception& e) {  // a number out of range (1e888) has no place
    return Error::at(file, {}, fmt::format("not JSON: {}", e.what()));
  }
  if (const auto wrong = shape_error(summary)) return Error::at(file, {}, *wrong);
  return summary;
}

}  // namespace ndcomp::report
