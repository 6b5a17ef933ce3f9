ndcomp_test(compensator_test SOURCES compensate_test.cpp programmed_geometry_test.cpp units_modes_test.cpp LIBS ndcomp::compensator fmt::fmt)
# The corrected program run by LinuxCNC's rs274 (one at a time: two side by side crash).
ndcomp_test(compensator_rs274_test ACCEPTANCE LOCK rs274 SOURCES rs274_written_test.cpp LIBS ndcomp::compensator fmt::fmt)
