# lsf_runtime: weights loader, frozen networks, renderer. Depends on lsf_core and lsf_model ONLY.
# Public headers: runtime/include/lsf/*.h (installed as <prefix>/include/lsf/), which include
# core and model headers as "core/xxx.h" and "model/xxx.h" (installed as <prefix>/include/core/
# and <prefix>/include/model/).
lsf_add_library(lsf_runtime
  INCLUDE_DIRS $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
               $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
               $<INSTALL_INTERFACE:include>
  PUBLIC_DEPS lsf_core lsf_model)
set_target_properties(lsf_runtime PROPERTIES EXPORT_NAME runtime)
add_library(lsf::runtime ALIAS lsf_runtime)

# The runtime must stay lean (DESIGN.md section 1): walk its whole link closure at configure
# time and stop if the trainer, the autodiff engine, the datasets or Ceres ever enter it.
function(lsf_runtime_link_closure target out)
  set(_seen ${${out}})
  foreach(_prop LINK_LIBRARIES INTERFACE_LINK_LIBRARIES)
    get_target_property(_libs ${target} ${_prop})
    if(NOT _libs)
      continue()
    endif()
    foreach(_lib ${_libs})
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" _lib "${_lib}")
      if(_lib IN_LIST _seen)
        continue()
      endif()
      list(APPEND _seen ${_lib})
      if(TARGET ${_lib})
        get_target_property(_type ${_lib} TYPE)
        get_target_property(_imported ${_lib} IMPORTED)
        if(NOT _imported)
          lsf_runtime_link_closure(${_lib} _seen)
        endif()
      endif()
    endforeach()
  endforeach()
  set(${out} ${_seen} PARENT_SCOPE)
endfunction()
set(_lsf_runtime_closure "")
lsf_runtime_link_closure(lsf_runtime _lsf_runtime_closure)
foreach(_forbidden lsf_autodiff lsf_train lsf_datasets lsf_bench_lib Ceres::ceres ceres)
  if(_forbidden IN_LIST _lsf_runtime_closure)
    message(FATAL_ERROR "lsf_runtime links ${_forbidden} (closure: ${_lsf_runtime_closure}); "
                        "the runtime must depend on lsf_core and lsf_model only")
  endif()
endforeach()
message(VERBOSE "lsf_runtime link closure: ${_lsf_runtime_closure}")

# The frozen networks' AVX2 + FMA and AVX-512 GEMMs, chosen at run time
# (runtime/frozen_network_avx2.cpp, runtime/frozen_network_avx512.cpp); only those translation
# units get the flags.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag("-mavx2 -mfma" LSF_RUNTIME_CXX_HAS_AVX2_FMA)
check_cxx_compiler_flag("-mavx512f -mavx2 -mfma" LSF_RUNTIME_CXX_HAS_AVX512)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|i.86)$")
  if(LSF_RUNTIME_CXX_HAS_AVX2_FMA)
    set_source_files_properties(frozen_network_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
  endif()
  if(LSF_RUNTIME_CXX_HAS_AVX2_FMA AND LSF_RUNTIME_CXX_HAS_AVX512)
    set_source_files_properties(frozen_network_avx512.cpp PROPERTIES COMPILE_OPTIONS
                                "-mavx512f;-mavx2;-mfma")
  endif()
endif()

# The built-in general model (README "The general model"): models/general.lsfw compiled into the
# runtime, regenerated when the file changes. Shader::general() decodes it.
set(_lsf_general_model ${PROJECT_SOURCE_DIR}/models/general.lsfw)
set(_lsf_general_cpp ${CMAKE_CURRENT_BINARY_DIR}/general_model_data.cpp)
add_custom_command(
  OUTPUT ${_lsf_general_cpp}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${_lsf_general_model} -DOUTPUT=${_lsf_general_cpp}
          -DSYMBOL=lsf_general_model -P ${PROJECT_SOURCE_DIR}/cmake/embed_file.cmake
  DEPENDS ${_lsf_general_model} ${PROJECT_SOURCE_DIR}/cmake/embed_file.cmake
  COMMENT "Embedding models/general.lsfw")
target_sources(lsf_runtime PRIVATE ${_lsf_general_cpp})
