cmake_minimum_required(VERSION 3.20)
project(lsf VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LSF_NATIVE "Compile with -march=native" OFF)
option(LSF_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(LSF_BUILD_TESTS "Build the GoogleTest suites" ON)
option(LSF_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang; with ASan + UBSan)" OFF)
# Each library and the `lsf` binary compiled as a few large sources (CMake's unity build): the
# headers (Eigen, fmt, CLI11, nlohmann-json) are parsed and their inline code optimised once per
# batch instead of once per file, which takes the from-scratch build (CI's and a new user's)
# from 18.2 to about 11.5 min on the 2-core machine. OFF compiles file by file, quicker to rebuild
# after a one-file edit.
option(LSF_UNITY_BUILD "Compile each library and the lsf binary in batches of sources" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(LSF_NATIVE)
  add_compile_options(-march=native)
endif()
if(LSF_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(LSF_FUZZ)
  # Every library is instrumented for libFuzzer's coverage; only the harnesses link its main
  # (tests/fuzz/CMakeLists.txt). scripts/fuzz.sh configures this build.
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LSF_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -gline-tables-only)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenImageIO REQUIRED)
# Debian's OpenImageIO config lists /usr/include/opencv4 (only needed for OIIO's OpenCV
# interop, which we don't use); drop it so the build does not require libopencv-dev.
foreach(_prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(_dirs OpenImageIO::OpenImageIO ${_prop})
  if(_dirs)
    list(FILTER _dirs EXCLUDE REGEX "opencv")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${_prop} "${_dirs}")
  endif()
endforeach()
# tinygltf is header-only here (core/tinygltf_impl.cpp compiles it); core/asset_gltf.cpp decodes
# Draco meshes with Draco's library, so only the header and that library are needed.
find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
find_package(draco REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Ceres REQUIRED)
find_library(TINYOBJLOADER_LIB tinyobjloader REQUIRED)
# MPI (Open MPI) for sharded datasets and data-parallel training: AUTO (the default) is on when
# find_package(MPI) finds it, so installing libopenmpi-dev is enough; ON requires it; OFF builds
# and runs as without. Only the `lsf` binary links it (cli/mpi_world.h); the libraries see
# core/communicator.h.
set(LSF_MPI AUTO CACHE STRING "MPI for sharded datasets and data-parallel training: AUTO, ON or OFF")
set_property(CACHE LSF_MPI PROPERTY STRINGS AUTO ON OFF)
set(MPI_CXX_SKIP_MPICXX ON)  # the C API only, not the deprecated C++ bindings
if(LSF_MPI STREQUAL "AUTO")
  find_package(MPI COMPONENTS CXX QUIET)
  set(_lsf_with_mpi ${MPI_CXX_FOUND})
elseif(LSF_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  set(_lsf_with_mpi ON)
else()
  set(_lsf_with_mpi OFF)
endif()
if(_lsf_with_mpi)
  set(LSF_WITH_MPI ON CACHE INTERNAL "lsf is built with MPI")
else()
  set(LSF_WITH_MPI OFF CACHE INTERNAL "lsf is built with MPI")
endif()
message(STATUS "lsf: MPI ${LSF_WITH_MPI} (LSF_MPI=${LSF_MPI})")

include(cmake/lsf_helpers.cmake)

add_subdirectory(core)
add_subdirectory(model)
add_subdirectory(autodiff)
add_subdirectory(datasets-synthetic)
add_subdirectory(train)
add_subdirectory(runtime)
add_subdirectory(cli)
add_subdirectory(bench)
include(cmake/lsf_install.cmake)  # find_package(lsf) -> lsf::runtime
if(LSF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
elseif(LSF_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
