ndcomp_module(core
  SOURCES src/diagnostic.cpp src/files.cpp
  PUBLIC_DEPS fmt::fmt)
