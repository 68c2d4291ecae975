# lsf_core: math, images, environment maps, SkyDome, SH, shading kernels, assets,
# ray casting, cameras, scene files, metrics: what any renderer needs (the model is in model/).
# Headers are included as "core/xxx.h".
lsf_add_library(lsf_core
  INCLUDE_DIRS $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  PUBLIC_DEPS Eigen3::Eigen spdlog::spdlog fmt::fmt TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE_DEPS OpenImageIO::OpenImageIO draco::draco embree ${TINYOBJLOADER_LIB})

target_compile_definitions(lsf_core PRIVATE
  TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE)
# It defines TINYGLTF_IMPLEMENTATION, which must not reach the sources batched after it.
set_source_files_properties(tinygltf_impl.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

# The GGX lobe table (core/shading/ggx_lobe.h) is computed at build time by its own quadrature.
# The generator is a host tool: optimised and without the sanitizers, whatever the build.
find_package(Threads REQUIRED)
add_executable(lsf_ggx_lobe_table_gen ${PROJECT_SOURCE_DIR}/cmake/tools/ggx_lobe_table_gen.cpp)
target_include_directories(lsf_ggx_lobe_table_gen PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(lsf_ggx_lobe_table_gen PRIVATE Eigen3::Eigen Threads::Threads)
target_compile_options(lsf_ggx_lobe_table_gen PRIVATE -O2 -fno-sanitize=all)
target_link_options(lsf_ggx_lobe_table_gen PRIVATE -fno-sanitize=all)
set(_lsf_ggx_lobe_cpp ${CMAKE_CURRENT_BINARY_DIR}/ggx_lobe_table.cpp)
add_custom_command(
  OUTPUT ${_lsf_ggx_lobe_cpp}
  COMMAND lsf_ggx_lobe_table_gen ${_lsf_ggx_lobe_cpp}
  DEPENDS lsf_ggx_lobe_table_gen
  COMMENT "Tabulating the GGX reflection lobe (core/shading/ggx_lobe.h)")
target_sources(lsf_core PRIVATE ${_lsf_ggx_lobe_cpp})
