# find_package(ndcomp): the installed ndcomp libraries as ndcomp::ndcomp (all of them) and
# ndcomp::<module>, with the Debian packages they build on.
include(CMakeFindDependencyMacro)
find_dependency(fmt)
find_dependency(nlohmann_json)
find_dependency(Eigen3 3.4 NO_MODULE)
find_dependency(tomlplusplus)
find_dependency(Ceres)
find_dependency(TBB)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_LIST_DIR})
find_dependency(dtl)
include(${CMAKE_CURRENT_LIST_DIR}/ndcompTargets.cmake)
