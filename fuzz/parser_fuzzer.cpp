// libFuzzer target: NC text -> parse -> resolve -> emit (unchanged must be byte-identical).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "ndcomp/emitter/emitter.hpp"
#include "ndcomp/parser/program.hpp"
#include "ndcomp/parser/resolve.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  auto parsed = ndcomp::nc::parse("fuzz.nc", text);
  ndcomp::nc::ResolveOptions options;
  options.max_executed_blocks = 100000;  // keeps every input fast; the bound itself is tested
  auto resolved = ndcomp::nc::resolve(parsed.program, options);
  (void)resolved;
  if (ndcomp::emit::emit(parsed.program, ndcomp::emit::ProgramEdit{}) != text) std::abort();
  return 0;
}
