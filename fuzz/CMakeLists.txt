# libFuzzer targets; configure with clang: -DCMAKE_CXX_COMPILER=clang++-14 -DNDCOMP_BUILD_FUZZERS=ON
add_executable(parser_fuzzer parser_fuzzer.cpp)
target_compile_options(parser_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(parser_fuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(parser_fuzzer PRIVATE ndcomp::parser ndcomp::emitter)
