ndcomp_test(parser_test
  SOURCES parse_test.cpp resolve_test.cpp arc_test.cpp bad_input_test.cpp corpus_test.cpp
          linuxcnc_oracle_test.cpp oword_test.cpp macro_test.cpp codes_test.cpp
  LIBS ndcomp::parser fmt::fmt)
target_include_directories(parser_test PRIVATE ${PROJECT_SOURCE_DIR}/parser/src)  # arc_of (arcs.hpp)
# LinuxCNC's rs274 on every corpus program: a process per program, the acceptance tier; two
# rs274 side by side crash (SIGBUS), so its tests run one at a time.
ndcomp_test(rs274_oracle_test ACCEPTANCE LOCK rs274
  SOURCES rs274_oracle_test.cpp
  LIBS ndcomp::parser fmt::fmt)
# Without the corpus its tests are skipped, saying where to point NDCOMP_CORPUS.
add_test(NAME Corpus.MissingCorpusSaysWhereToPointIt
         COMMAND ${CMAKE_COMMAND} -E env NDCOMP_CORPUS=/no/such/corpus $<TARGET_FILE:parser_test> --gtest_filter=Corpus.*)
set_tests_properties(Corpus.MissingCorpusSaysWhereToPointIt PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION "corpus not found at /no/such/corpus: set NDCOMP_CORPUS to a copy of it \\(README, \"Tests and the corpus\"\\)")
