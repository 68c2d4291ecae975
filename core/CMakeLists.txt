# lsf_core: math, images, environment maps, SkyDome, SH, shading kernels, assets,
# ray casting, cameras, scene files, metrics. Headers are included as "core/xxx.h".
lsf_add_library(lsf_core
  INCLUDE_DIRS $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  PUBLIC_DEPS Eigen3::Eigen spdlog::spdlog fmt::fmt TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE_DEPS OpenImageIO::OpenImageIO TinyGLTF::TinyGLTF embree ${TINYOBJLOADER_LIB})

# The light-sum kernel's AVX2 + FMA build, chosen at run time by a CPU check
# (core/shading_light_sums.h), so a default portable build still gets the wide kernel where the
# machine has it. Only that translation unit gets the flags.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2 -mfma" LSF_CXX_HAS_AVX2_FMA)
if(LSF_CXX_HAS_AVX2_FMA AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|i.86)$")
  set_source_files_properties(shading_light_sums_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
endif()
