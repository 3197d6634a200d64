# The installed package: headers under <prefix>/include/ishot/ (the source tree's folders, so
# "localizer/localize/localizer.hpp" resolves as it does here; <ishot/version.hpp> through
# <prefix>/include), the static libraries, the `ishot` executable and ishotConfig.cmake for
# find_package(ishot CONFIG).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# The umbrella: every library (the target name `ishot` is the executable's).
get_property(ishot_libraries GLOBAL PROPERTY ISHOT_LIBRARIES)
add_library(ishot_all INTERFACE)
add_library(ishot::ishot ALIAS ishot_all)
set_target_properties(ishot_all PROPERTIES EXPORT_NAME ishot)
target_link_libraries(ishot_all INTERFACE ishot_version ${ishot_libraries})

install(TARGETS ${ishot_libraries} ishot_version ishot_all EXPORT ishotTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS ishot RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(folder platform driver report calib config localizer pipeline runtime sim workflow)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${folder} DESTINATION include/ishot
          FILES_MATCHING PATTERN "*.hpp")
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/generated/ishot/version.hpp DESTINATION include/ishot)

set(ISHOT_WITH_NANOFLANN OFF)
if(TARGET nanoflann::nanoflann)
  set(ISHOT_WITH_NANOFLANN ON)
endif()
set(config_dir ${CMAKE_INSTALL_LIBDIR}/cmake/ishot)
install(EXPORT ishotTargets NAMESPACE ishot:: DESTINATION ${config_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/ishotConfig.cmake.in
  ${PROJECT_BINARY_DIR}/ishotConfig.cmake INSTALL_DESTINATION ${config_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/ishotConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/ishotConfig.cmake ${PROJECT_BINARY_DIR}/ishotConfigVersion.cmake
        DESTINATION ${config_dir})
