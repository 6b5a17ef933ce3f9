// libFuzzer target: CSV text -> parse_csv; a table that reads must index consistently.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "ndcomp/core/csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto r = ndcomp::parse_csv("fuzz.csv", text);
  if (r.table && r.table->values.size() != r.table->rows() * r.table->columns.size()) std::abort();
  return 0;
}
