# Warnings and include root shared by every ishot target.
function(ishot_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion)
  if(ISHOT_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# ishot_library(NAME SOURCES... [DEPS ...] [PRIVATE_DEPS ...]) -> target ishot_NAME, alias
# ishot::NAME, exported by the install as ishot::NAME (cmake/IshotPackage.cmake). Headers are
# included by their path from the source root ("localizer/localize/localizer.hpp"); installed,
# that root is <prefix>/include/ishot.
function(ishot_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(ishot_${name} STATIC ${ARG_SOURCES})
  add_library(ishot::${name} ALIAS ishot_${name})
  set_target_properties(ishot_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(ishot_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                  $<INSTALL_INTERFACE:include/ishot>)
  target_link_libraries(ishot_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  ishot_target_defaults(ishot_${name})
  set_property(GLOBAL APPEND PROPERTY ISHOT_LIBRARIES ishot_${name})
endfunction()
