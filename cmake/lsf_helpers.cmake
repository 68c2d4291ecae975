# Sources are globbed per library so that adding a file never needs a CMake edit;
# CONFIGURE_DEPENDS re-globs on every build.
function(lsf_glob_sources out dir)
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS "${dir}/*.cpp")
  set(${out} ${_srcs} PARENT_SCOPE)
endfunction()

# One test executable per tests/<lib>/<name>_test.cpp, so a broken suite never hides the others.
function(lsf_add_test_dir lib)
  cmake_parse_arguments(ARG "NEEDS_CLI" "" "LINK" ${ARGN})
  file(GLOB _tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${lib}/*_test.cpp")
  foreach(_t ${_tests})
    get_filename_component(_name ${_t} NAME_WE)
    set(_exe "${lib}_${_name}")
    add_executable(${_exe} ${_t})
    target_precompile_headers(${_exe} REUSE_FROM lsf_test_pch)
    target_link_libraries(${_exe} PRIVATE ${ARG_LINK} GTest::gtest GTest::gtest_main lsf_test_support)
    if(ARG_NEEDS_CLI)
      add_dependencies(${_exe} lsf)  # these tests run the `lsf` binary
    endif()
    gtest_discover_tests(${_exe} DISCOVERY_TIMEOUT 120
      PROPERTIES ENVIRONMENT "LSF_TEST_TMP=${CMAKE_BINARY_DIR}/test-tmp")
  endforeach()
endfunction()

# The unity build of a library or the binary (LSF_UNITY_BUILD, top-level CMakeLists.txt). Sources
# with their own compile options (the AVX2 / AVX-512 kernels) are compiled alone by CMake.
function(lsf_unity_build target)
  set_target_properties(${target} PROPERTIES UNITY_BUILD ${LSF_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 8)
endfunction()

# A library from every .cpp under its folder; header-only (INTERFACE) while it has none.
# PUBLIC_DEPS / PRIVATE_DEPS are linked accordingly.
function(lsf_add_library name)
  cmake_parse_arguments(ARG "" "" "PUBLIC_DEPS;PRIVATE_DEPS;INCLUDE_DIRS" ${ARGN})
  lsf_glob_sources(_srcs ${CMAKE_CURRENT_SOURCE_DIR})
  if(_srcs)
    add_library(${name} STATIC ${_srcs})
    lsf_unity_build(${name})
    target_include_directories(${name} PUBLIC ${ARG_INCLUDE_DIRS})
    target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${ARG_INCLUDE_DIRS})
    target_link_libraries(${name} INTERFACE ${ARG_PUBLIC_DEPS})
  endif()
endfunction()
