ndcomp_module(compensator
  SOURCES src/compensate.cpp src/corrected_program.cpp src/junction_guard.cpp src/measured.cpp src/node.cpp
  PUBLIC_DEPS ndcomp::predictor ndcomp::estimator ndcomp::emitter
  PRIVATE_DEPS fmt::fmt)
