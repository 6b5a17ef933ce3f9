ndcomp_test(parser_test
  SOURCES parse_test.cpp resolve_test.cpp arc_test.cpp bad_input_test.cpp corpus_test.cpp
          linuxcnc_oracle_test.cpp
  LIBS ndcomp::parser fmt::fmt)
