ndcomp_module(emitter
  SOURCES src/emitter.cpp src/diff.cpp
  PUBLIC_DEPS ndcomp::parser nlohmann_json::nlohmann_json
  PRIVATE_DEPS fmt::fmt dtl::dtl)
