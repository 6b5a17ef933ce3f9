ndcomp_test(estimator_test SOURCES ideal_path_test.cpp norm_minimax_test.cpp minimax_test.cpp zone_test.cpp estimate_test.cpp design_curve_test.cpp LIBS ndcomp::estimator fmt::fmt
  WHOLE_CHAIN Estimate.KnownZoneOfAHelixWithARadialDeviation MinimumZone.KnownZoneOfAPlanarCircleWithANormalDeviation
    MinimumZone.NoPerturbationLowersTheZone)
ndcomp_test(estimator_shipped_test ACCEPTANCE SOURCES shipped_test.cpp LIBS ndcomp::estimator ndcomp::predictor ndcomp::testpiece fmt::fmt)
ndcomp_test(estimator_zone_optimum_test ACCEPTANCE SOURCES zone_optimum_test.cpp LIBS ndcomp::estimator ndcomp::predictor NLopt::nlopt fmt::fmt)
