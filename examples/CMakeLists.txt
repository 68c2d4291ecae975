# A program that uses the installed lsf runtime:
#   cmake -S examples -B build-example -DCMAKE_PREFIX_PATH=<lsf install prefix>
#   cmake --build build-example && build-example/lsf_render_example model.lsfw head.glb env.exr out.exr
cmake_minimum_required(VERSION 3.20)
project(lsf_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(lsf 0.1 REQUIRED)
add_executable(lsf_render_example render_example.cpp)
target_link_libraries(lsf_render_example PRIVATE lsf::runtime)
