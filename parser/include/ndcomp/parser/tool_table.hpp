#pragma once
/// A LinuxCNC tool table (`T1 P1 Z25.4 D6 ;comment` per line): the tool numbers and their
/// length offsets along Z, which G43 H applies. The other columns (pocket, diameter, X ...) are
/// read past.

#include <string>
#include <string_view>
#include <vector>

#include "ndcomp/core/expected.hpp"
#include "ndcomp/parser/resolve.hpp"

namespace ndcomp::nc {

/// Reads `text` of the tool table `file`; its lengths are in `mm_per_unit` (1: mm, ndcomp's
/// file unit; 25.4 for a table in inch). A bad line is an error `file:line:column: ...`.
Expected<std::vector<ToolEntry>> read_tool_table(const std::string& file, std::string_view text,
                                                 double mm_per_unit = 1.0);

}  // namespace ndcomp::nc
