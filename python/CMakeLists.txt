# python/: `import ishot`, the pybind11 module _ishot (bindings.hpp) under the package ishot/
# (ishot/__init__.py, type stubs). Built into <build>/python/ishot, so PYTHONPATH=<build>/python
# imports it; `cmake --install` puts the package into ISHOT_PYTHON_INSTALL_DIR under the prefix.
if(ISHOT_SANITIZE OR ISHOT_TSAN OR ISHOT_FUZZ)
  # A sanitizer's runtime must be loaded first; a plain python3 cannot load such a module.
  message(STATUS "Python module skipped in sanitizer and fuzz builds")
  return()
endif()

# The interpreter: Python3_EXECUTABLE when given, else the first python3 that imports numpy. A
# python3 of pyenv or a venv first on PATH often lacks Debian's python3-numpy, which
# /usr/bin/python3 (Debian's own) has.
if(NOT Python3_EXECUTABLE)
  find_program(ishot_path_python python3 NO_CACHE)
  foreach(candidate IN ITEMS ${ishot_path_python} /usr/bin/python3)
    if(EXISTS "${candidate}")
      execute_process(COMMAND "${candidate}" -c "import numpy" RESULT_VARIABLE has_numpy
                      OUTPUT_QUIET ERROR_QUIET)
      if(has_numpy EQUAL 0)
        set(Python3_EXECUTABLE "${candidate}" CACHE FILEPATH "Interpreter of the ishot module")
        break()
      endif()
    endif()
  endforeach()
endif()
find_package(Python3 3.9 QUIET COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND OR NOT Python3_EXECUTABLE)
  message(STATUS "Python module skipped: needs python3 with numpy, its headers and pybind11 "
                 "(apt-get install python3-dev python3-numpy pybind11-dev)")
  return()
endif()
execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import numpy" RESULT_VARIABLE has_numpy
                OUTPUT_QUIET ERROR_QUIET)
if(NOT has_numpy EQUAL 0)
  message(STATUS "Python module skipped: ${Python3_EXECUTABLE} has no numpy")
  return()
endif()
message(STATUS "Python module for ${Python3_EXECUTABLE} (${Python3_VERSION})")

file(GLOB PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(ishot_python MODULE ${PYTHON_SOURCES})
set_target_properties(ishot_python PROPERTIES OUTPUT_NAME _ishot
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/ishot)
target_include_directories(ishot_python PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(ishot_python PRIVATE ishot::workflow ishot::version)
ishot_target_defaults(ishot_python)

set(package_files __init__.py __init__.pyi py.typed)
foreach(f IN LISTS package_files)
  configure_file(ishot/${f} ${PROJECT_BINARY_DIR}/python/ishot/${f} COPYONLY)
endforeach()

# Relative to the install prefix: lib/python3.X/site-packages (dist-packages for Debian's python3,
# whose path holds /usr/local/lib/python3.X/dist-packages: the default prefix needs nothing more).
get_filename_component(site_name "${Python3_SITEARCH}" NAME)
set(ISHOT_PYTHON_INSTALL_DIR
    "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${site_name}"
    CACHE STRING "Folder of the installed Python package, relative to the install prefix")
install(TARGETS ishot_python LIBRARY DESTINATION ${ISHOT_PYTHON_INSTALL_DIR}/ishot)
list(TRANSFORM package_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ishot/)
install(FILES ${package_files} DESTINATION ${ISHOT_PYTHON_INSTALL_DIR}/ishot)

# For tests/python (ctest): the interpreter and where the package is.
set(ISHOT_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
