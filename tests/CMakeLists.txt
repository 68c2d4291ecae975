include(GoogleTest)
find_package(GTest REQUIRED)
add_library(lsf_test_support INTERFACE)
target_include_directories(lsf_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/test-tmp)
target_compile_definitions(lsf_test_support INTERFACE
  LSF_CLI_PATH="$<TARGET_FILE:lsf>" LSF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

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
