# The `lsf` binary. Every cli/cmd_*.cpp registers its subcommand through a static
# Registrar (cli/command.h); files are compiled straight into the executable so the
# registrars are never dropped by the linker.
lsf_glob_sources(LSF_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
add_executable(lsf ${LSF_CLI_SOURCES})
# Unity batches: each cmd_*.cpp keeps its options, run() and registrar in a namespace of its own
# name (anonymous ones would merge within a batch).
lsf_unity_build(lsf)
target_link_libraries(lsf PRIVATE lsf_core lsf_model lsf_autodiff lsf_datasets lsf_train lsf_runtime
  lsf_bench_lib CLI11::CLI11 Ceres::ceres)
if(LSF_WITH_MPI)
  target_link_libraries(lsf PRIVATE MPI::MPI_CXX)
  target_compile_definitions(lsf PRIVATE LSF_MPI=1)
endif()
