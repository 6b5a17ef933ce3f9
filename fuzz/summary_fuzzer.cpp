// libFuzzer target: text -> read_compensation_summary, as `report --compensation` reads it; a
// summary that reads must carry every key the page reads with its type.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "ndcomp/report/report.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto r = ndcomp::report::read_compensation_summary("fuzz.json", text);
  if (r && (!(*r)["iterations"].is_array() || !(*r)["best"].is_number_unsigned())) std::abort();
  return 0;
}
