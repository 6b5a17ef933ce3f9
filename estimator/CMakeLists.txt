ndcomp_module(estimator
  SOURCES src/ideal_path.cpp src/norm_minimax.cpp src/minimax.cpp src/zone.cpp src/estimate.cpp src/design_curve.cpp
  PUBLIC_DEPS ndcomp::kinematics Eigen3::Eigen
  PRIVATE_DEPS fmt::fmt TBB::tbb)
