# ishot::version: <ishot/version.hpp>, generated with the project version (ishot::version()).
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.hpp.in
               ${PROJECT_BINARY_DIR}/generated/ishot/version.hpp @ONLY)
add_library(ishot_version INTERFACE)
add_library(ishot::version ALIAS ishot_version)
set_target_properties(ishot_version PROPERTIES EXPORT_NAME version)
target_include_directories(ishot_version INTERFACE
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated> $<INSTALL_INTERFACE:include>)
