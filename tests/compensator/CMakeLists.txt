ndcomp_test(compensator_test SOURCES compensate_test.cpp programmed_geometry_test.cpp LIBS ndcomp::compensator fmt::fmt)
