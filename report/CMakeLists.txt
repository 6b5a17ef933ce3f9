ndcomp_module(report
  SOURCES src/run.cpp src/summary.cpp src/plots.cpp src/html.cpp src/gnuplot.cpp
  PUBLIC_DEPS ndcomp::compensator ndcomp::emitter nlohmann_json::nlohmann_json
  PRIVATE_DEPS fmt::fmt)
