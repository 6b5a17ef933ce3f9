# A CAM pipeline's post step built against an installed ndcomp:
#   cmake -S examples/embed -B build-embed -DCMAKE_PREFIX_PATH=<ndcomp's install prefix>
cmake_minimum_required(VERSION 3.25)
project(ndcomp_embed LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(ndcomp 0.1 REQUIRED)
add_executable(post_compensate post_compensate.cpp)
target_link_libraries(post_compensate PRIVATE ndcomp::ndcomp)
