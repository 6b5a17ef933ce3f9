ndcomp_module(testpiece
  SOURCES src/testpiece.cpp
  PUBLIC_DEPS ndcomp::kinematics
  PRIVATE_DEPS fmt::fmt)
