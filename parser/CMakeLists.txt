ndcomp_module(parser
  SOURCES src/parse.cpp src/resolve.cpp src/calls.cpp src/expressions.cpp src/canned_cycles.cpp src/arcs.cpp src/work_frames.cpp src/straight_code.cpp src/codes.cpp src/control_flow.cpp src/tool_table.cpp src/geometry.cpp src/toolpath_io.cpp
  PUBLIC_DEPS ndcomp::core
  PRIVATE_DEPS fmt::fmt nlohmann_json::nlohmann_json)
