ndcomp_test(testpiece_test SOURCES testpiece_test.cpp LIBS ndcomp::testpiece ndcomp::parser fmt::fmt)
target_compile_definitions(testpiece_test PRIVATE NDCOMP_VERSION_FOR_TESTS="${PROJECT_VERSION}")
