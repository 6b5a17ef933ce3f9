# libFuzzer targets; configure with clang: -DCMAKE_CXX_COMPILER=clang++-14 -DNDCOMP_BUILD_FUZZERS=ON
function(ndcomp_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE ${ARGN})
endfunction()
ndcomp_fuzzer(parser_fuzzer ndcomp::parser ndcomp::emitter)
ndcomp_fuzzer(machine_fuzzer ndcomp::kinematics)
