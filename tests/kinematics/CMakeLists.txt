ndcomp_test(kinematics_test SOURCES machine_test.cpp kinematics_test.cpp LIBS ndcomp::kinematics fmt::fmt)
