# Benchmarks are library code (bench/*.cpp -> lsf_bench_lib) reached from `lsf bench ...`,
# so every figure in bench/RESULTS.md comes from a command a user can run.
lsf_add_library(lsf_bench_lib
  INCLUDE_DIRS $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  PUBLIC_DEPS lsf_core lsf_model lsf_autodiff lsf_datasets lsf_train lsf_runtime Ceres::ceres
  PRIVATE_DEPS embree)
