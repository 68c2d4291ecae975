include(GoogleTest)
find_package(GTest REQUIRED)
add_library(lsf_test_support INTERFACE)
target_include_directories(lsf_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
# The precompiled header's libraries (below), so every suite compiles with the flags it was built
# with and links what its inline code calls.
target_link_libraries(lsf_test_support INTERFACE Eigen3::Eigen fmt::fmt spdlog::spdlog
  nlohmann_json::nlohmann_json)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/test-tmp)
target_compile_definitions(lsf_test_support INTERFACE
  LSF_CLI_PATH="$<TARGET_FILE:lsf>" LSF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The headers nearly every suite parses, precompiled once and reused by each test executable
# (lsf_add_test_dir): a test file is small, its compile mostly these headers. The anchor is an
# executable built like the tests, so the flags the precompiled header needs match theirs.
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/lsf_test_pch.cpp CONTENT "")
add_executable(lsf_test_pch ${CMAKE_CURRENT_BINARY_DIR}/lsf_test_pch.cpp)
target_link_libraries(lsf_test_pch PRIVATE lsf_core GTest::gtest GTest::gtest_main lsf_test_support)
target_precompile_headers(lsf_test_pch PRIVATE <gtest/gtest.h> <Eigen/Core> <Eigen/Geometry>
  <fmt/format.h> <nlohmann/json.hpp> <spdlog/spdlog.h> <cmath> <filesystem> <string> <vector>)

lsf_add_test_dir(core LINK lsf_core Ceres::ceres)
lsf_add_test_dir(model LINK lsf_model Ceres::ceres)
lsf_add_test_dir(autodiff LINK lsf_autodiff)
lsf_add_test_dir(datasets LINK lsf_datasets)
lsf_add_test_dir(train LINK lsf_train Ceres::ceres)
lsf_add_test_dir(runtime LINK lsf_runtime lsf_train)
# The installed-package test installs this build tree and builds examples/ against it.
target_compile_definitions(runtime_install_test PRIVATE LSF_BINARY_DIR="${CMAKE_BINARY_DIR}"
  LSF_CMAKE_COMMAND="${CMAKE_COMMAND}" LSF_CMAKE_GENERATOR="${CMAKE_GENERATOR}"
  LSF_CXX_COMPILER="${CMAKE_CXX_COMPILER}")
add_dependencies(runtime_cli_test lsf)  # runs `lsf render` / `lsf eval`
lsf_add_test_dir(cli NEEDS_CLI LINK lsf_core lsf_model)
# Numerical stress (bench/stress_cases.h): the fast cases of `lsf bench stress`.
lsf_add_test_dir(stress NEEDS_CLI LINK lsf_bench_lib)
lsf_add_test_dir(bench LINK lsf_bench_lib Ceres::ceres)
# The fuzz harnesses' committed corpora, replayed as tests (tests/fuzz/CMakeLists.txt).
add_subdirectory(fuzz)
