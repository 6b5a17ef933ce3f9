ndcomp_module(predictor
  SOURCES src/scurve.cpp src/path.cpp src/planner.cpp src/interpolator.cpp src/servo.cpp src/drive_figures.cpp src/simulate.cpp src/identify.cpp
  PUBLIC_DEPS ndcomp::kinematics ndcomp::parser
  PRIVATE_DEPS fmt::fmt Ceres::ceres TBB::tbb)
