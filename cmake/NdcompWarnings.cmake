# Warnings and sanitizers as INTERFACE targets, linked PRIVATE by every ndcomp target.
add_library(ndcomp_warnings INTERFACE)
target_compile_options(ndcomp_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion $<$<BOOL:${NDCOMP_WARNINGS_AS_ERRORS}>:-Werror>)

add_library(ndcomp_sanitizers INTERFACE)
if(NDCOMP_SANITIZE)
  target_compile_options(ndcomp_sanitizers INTERFACE -fsanitize=address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(ndcomp_sanitizers INTERFACE -fsanitize=address,undefined)
endif()
if(NDCOMP_BUILD_FUZZERS)
  # Coverage instrumentation in every library, or libFuzzer is blind to the code it tests.
  target_compile_options(ndcomp_sanitizers INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-omit-frame-pointer)
  target_link_options(ndcomp_sanitizers INTERFACE -fsanitize=address,undefined)
endif()

set_target_properties(ndcomp_warnings PROPERTIES EXPORT_NAME warnings)
set_target_properties(ndcomp_sanitizers PROPERTIES EXPORT_NAME sanitizers)
install(TARGETS ndcomp_warnings ndcomp_sanitizers EXPORT ndcompTargets)

# One call per module library: alias, include directory, warnings, installed as ndcomp::name
# with its headers.
function(ndcomp_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(ndcomp_${name} ${ARG_SOURCES})
  add_library(ndcomp::${name} ALIAS ndcomp_${name})
  set_target_properties(ndcomp_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(ndcomp_${name} PUBLIC
                             $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(ndcomp_${name} PUBLIC ${ARG_PUBLIC_DEPS} ndcomp_sanitizers
                        PRIVATE ${ARG_PRIVATE_DEPS} ndcomp_warnings)
  install(TARGETS ndcomp_${name} EXPORT ndcompTargets)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
