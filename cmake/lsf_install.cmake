# Install + package config of the lean runtime: `find_package(lsf)` then link `lsf::runtime`
# (examples/ builds that way). Installs lsf_core, lsf_model and lsf_runtime (static), the core
# and model headers (<prefix>/include/core/*.h, model/*.h, included as "core/xxx.h",
# "model/xxx.h") and the runtime's public headers
# (<prefix>/include/lsf/*.h). Nothing of autodiff / train / datasets / Ceres is installed or
# exported; install(EXPORT) would fail if lsf_runtime ever linked one of them.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

target_include_directories(lsf_core INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(lsf_core PROPERTIES EXPORT_NAME core)
target_include_directories(lsf_model INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(lsf_model PROPERTIES EXPORT_NAME model)

install(TARGETS lsf_core lsf_model lsf_runtime EXPORT lsfTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/core/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/core
  FILES_MATCHING PATTERN "*.h")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/model/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/model
  FILES_MATCHING PATTERN "*.h")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/runtime/include/lsf DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

set(LSF_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/lsf)
install(EXPORT lsfTargets NAMESPACE lsf:: DESTINATION ${LSF_CMAKE_INSTALL_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/lsfConfig.cmake.in
  ${PROJECT_BINARY_DIR}/lsfConfig.cmake INSTALL_DESTINATION ${LSF_CMAKE_INSTALL_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/lsfConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/lsfConfig.cmake ${PROJECT_BINARY_DIR}/lsfConfigVersion.cmake
  DESTINATION ${LSF_CMAKE_INSTALL_DIR})
# The general model is compiled into lsf_runtime; the file goes along for other tools.
install(FILES ${PROJECT_SOURCE_DIR}/models/general.lsfw DESTINATION ${CMAKE_INSTALL_DATADIR}/lsf/models)
