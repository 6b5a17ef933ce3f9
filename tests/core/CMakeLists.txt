ndcomp_test(core_test SOURCES diagnostic_test.cpp files_test.cpp csv_test.cpp progress_test.cpp LIBS ndcomp::core)
