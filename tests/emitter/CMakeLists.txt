ndcomp_test(emitter_test SOURCES emitter_test.cpp diff_test.cpp LIBS ndcomp::emitter fmt::fmt)
