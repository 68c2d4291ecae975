# lsf_model: the model, defined once (DESIGN.md section 1): its config and weights file, the
# preparation of an asset, the features, lighting, visibility, transmission and diffusion terms,
# the network side of the forward pass (forward.h), the shading model and its light sums. The
# trainer and the runtime both build on it. Headers are included as
# "model/xxx.h". Depends on lsf_core only.
lsf_add_library(lsf_model
  INCLUDE_DIRS $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  PUBLIC_DEPS lsf_core)

# The light-sum kernel's AVX2 + FMA and AVX-512 builds, chosen at run time by a CPU check
# (model/shading_light_sums.h), so a default portable build still gets the wide kernels where the
# machine has them. Only those translation units get the flags.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2 -mfma" LSF_CXX_HAS_AVX2_FMA)
check_cxx_compiler_flag("-mavx512f -mavx512vl -mavx2 -mfma" LSF_CXX_HAS_AVX512)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|i.86)$")
  if(LSF_CXX_HAS_AVX2_FMA)
    set_source_files_properties(shading_light_sums_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  endif()
  if(LSF_CXX_HAS_AVX2_FMA AND LSF_CXX_HAS_AVX512)
    set_source_files_properties(shading_light_sums_avx512.cpp PROPERTIES COMPILE_OPTIONS
                                "-mavx512f;-mavx512vl;-mavx2;-mfma")
  endif()
endif()
