add_executable(parser_benchmark parser_benchmark.cpp)
target_link_libraries(parser_benchmark PRIVATE ndcomp::parser ndcomp::emitter benchmark::benchmark
                      ndcomp_warnings)
