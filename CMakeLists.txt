cmake_minimum_required(VERSION 3.25)
project(ndcomp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(NDCOMP_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" ON)
option(NDCOMP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NDCOMP_BUILD_BENCHMARKS "Build the Google Benchmark programs in bench/" OFF)
option(NDCOMP_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
include(CTest)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(NdcompWarnings)

find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(dtl REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(Ceres REQUIRED)
find_package(TBB REQUIRED)

add_subdirectory(core)
add_subdirectory(parser)
add_subdirectory(kinematics)
add_subdirectory(testpiece)
add_subdirectory(predictor)
add_subdirectory(estimator)
add_subdirectory(emitter)
add_subdirectory(compensator)
add_subdirectory(report)
add_subdirectory(programs)

# The library for CAM pipelines: `find_package(ndcomp)` and `ndcomp::ndcomp` (every module), or
# a module alone (ndcomp::parser, ndcomp::compensator, ...); examples/embed uses it.
add_library(ndcomp_all INTERFACE)
set_target_properties(ndcomp_all PROPERTIES EXPORT_NAME ndcomp)
target_link_libraries(ndcomp_all INTERFACE ndcomp::core ndcomp::parser ndcomp::kinematics ndcomp::testpiece
                      ndcomp::predictor ndcomp::estimator ndcomp::emitter ndcomp::compensator ndcomp::report)
install(TARGETS ndcomp_all EXPORT ndcompTargets)
set(package_dir ${CMAKE_INSTALL_LIBDIR}/cmake/ndcomp)
install(EXPORT ndcompTargets NAMESPACE ndcomp:: DESTINATION ${package_dir})
include(CMakePackageConfigHelpers)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ndcompConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES cmake/ndcompConfig.cmake cmake/Finddtl.cmake ${CMAKE_CURRENT_BINARY_DIR}/ndcompConfigVersion.cmake
        DESTINATION ${package_dir})

if(BUILD_TESTING)
  find_package(GTest REQUIRED)
  find_package(NLopt REQUIRED)  # the independent minimum-zone fit of the estimator's tests
  add_subdirectory(tests)
endif()
if(NDCOMP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(NDCOMP_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
