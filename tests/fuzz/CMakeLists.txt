# One fuzz harness per format lsf reads (README "Fuzzing"), tests/fuzz/<format>_fuzz.cpp, each
# calling the entry point a user calls. With LSF_FUZZ (clang) every harness is a libFuzzer
# executable, fuzz_<format>, that scripts/fuzz.sh runs over tests/fuzz/corpus/<format>/.
# Otherwise each is linked with replay_main.cpp and replays that corpus (seeds and every crash
# input found so far) as the test Fuzz.<format>_corpus, so the Release and ASan suites catch a
# regression without fuzzing.
set(_lsf_fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

# The libraries each harness needs: only those are compiled in the fuzz build.
set(_lsf_fuzz_libs_gltf lsf_core)
set(_lsf_fuzz_libs_obj lsf_core)
set(_lsf_fuzz_libs_off lsf_core)
set(_lsf_fuzz_libs_image lsf_core)
set(_lsf_fuzz_libs_scene lsf_core)
set(_lsf_fuzz_libs_prepared lsf_model)
set(_lsf_fuzz_libs_weights lsf_model)
if(LSF_FUZZ)
  # The training config and the checkpoint reader, without the trainer: these sources alone
  # (and the autodiff ones they call), so the fuzz build compiles neither the datasets nor the
  # autodiff ops, to keep scripts/test.sh within its budget. A link error here means one of
  # them calls a new file: add it.
  add_library(lsf_fuzz_train_io STATIC
    ${PROJECT_SOURCE_DIR}/train/train_config.cpp ${PROJECT_SOURCE_DIR}/train/checkpoint.cpp
    ${PROJECT_SOURCE_DIR}/autodiff/serialize.cpp ${PROJECT_SOURCE_DIR}/autodiff/schedule.cpp
    ${PROJECT_SOURCE_DIR}/autodiff/tensor.cpp ${PROJECT_SOURCE_DIR}/autodiff/parameter.cpp
    ${PROJECT_SOURCE_DIR}/autodiff/optimizer.cpp ${PROJECT_SOURCE_DIR}/autodiff/optimizers/adam.cpp
    ${PROJECT_SOURCE_DIR}/autodiff/optimizers/sgd.cpp)
  target_include_directories(lsf_fuzz_train_io PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(lsf_fuzz_train_io PUBLIC lsf_model TBB::tbb)
  set(_lsf_fuzz_libs_train_config lsf_fuzz_train_io)
  set(_lsf_fuzz_libs_checkpoint lsf_fuzz_train_io)
else()
  set(_lsf_fuzz_libs_train_config lsf_train)
  set(_lsf_fuzz_libs_checkpoint lsf_train)
endif()

file(GLOB _lsf_fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
set(_lsf_fuzz_targets "")
foreach(_src ${_lsf_fuzz_sources})
  get_filename_component(_name ${_src} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" _format ${_name})
  if(NOT DEFINED _lsf_fuzz_libs_${_format})
    message(FATAL_ERROR "tests/fuzz/${_name}.cpp: add _lsf_fuzz_libs_${_format} (its libraries)")
  endif()
  if(LSF_FUZZ)
    set(_exe fuzz_${_format})
    add_executable(${_exe} ${_src})
    target_link_options(${_exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(_exe fuzz_${_format}_replay)
    add_executable(${_exe} ${_src} ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
    add_test(NAME Fuzz.${_format}_corpus COMMAND ${_exe} ${_lsf_fuzz_corpus}/${_format})
    # Under the ASan suite: the third-party leaks scripts/fuzz.sh suppresses too.
    set_tests_properties(Fuzz.${_format}_corpus PROPERTIES ENVIRONMENT
      "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0")
  endif()
  target_include_directories(${_exe} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${_exe} PRIVATE ${_lsf_fuzz_libs_${_format}})
  list(APPEND _lsf_fuzz_targets ${_exe})
endforeach()
add_custom_target(lsf_fuzzers DEPENDS ${_lsf_fuzz_targets})

# The seed corpora's generator (tests/fuzz/corpus/README.md): small valid files of every format,
# written by the project's own writers.
if(NOT LSF_FUZZ)
  add_executable(lsf_fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/make_corpus.cpp)
  target_include_directories(lsf_fuzz_corpus PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(lsf_fuzz_corpus PRIVATE lsf_train)
endif()
