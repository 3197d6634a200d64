# Every tests/<folder>/*_test.cpp is its own gtest executable test_<name>, registered with ctest.
add_library(ishot_test_support INTERFACE)
target_include_directories(ishot_test_support INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_definitions(ishot_test_support INTERFACE
  ISHOT_SHARED_DATA_DEFAULT="${ISHOT_SHARED_DATA}")
target_link_libraries(ishot_test_support INTERFACE GTest::gtest GTest::gtest_main GTest::gmock
                                                   nlohmann_json::nlohmann_json)

function(ishot_add_tests folder)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  foreach(source ${test_sources})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE ishot_test_support ${ARG_DEPS})
    ishot_target_defaults(${name})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "ISHOT_BINARY_DIR=${PROJECT_BINARY_DIR}")
  endforeach()
endfunction()

ishot_add_tests(platform DEPS ishot::platform)
ishot_add_tests(report DEPS ishot::report)
ishot_add_tests(driver/decode DEPS ishot::driver_decode)
ishot_add_tests(driver/io DEPS ishot::driver_io)
ishot_add_tests(tools DEPS ishot::driver_io ishot::report)
ishot_add_tests(calib DEPS ishot::calib ishot::config)
ishot_add_tests(config DEPS ishot::config ishot::driver_decode)
ishot_add_tests(localizer/features DEPS ishot::localizer_features)
ishot_add_tests(localizer/eval DEPS ishot::localizer_eval ishot::report)
ishot_add_tests(localizer/places DEPS ishot::localizer_places)
ishot_add_tests(localizer/match DEPS ishot::localizer_match)
ishot_add_tests(localizer/verify DEPS ishot::localizer_verify)
ishot_add_tests(localizer/icp DEPS ishot::localizer_icp)
ishot_add_tests(localizer/place_db DEPS ishot::localizer_place_db)
ishot_add_tests(localizer/localize DEPS ishot::localizer_localize)
ishot_add_tests(localizer/voting DEPS ishot::localizer_voting ishot::report)
ishot_add_tests(localizer/baselines DEPS ishot::localizer_baselines)
if(TARGET ishot::pipeline)
  ishot_add_tests(pipeline DEPS ishot::pipeline ishot::sim_scenario)
endif()
if(TARGET ishot::runtime)
  ishot_add_tests(runtime DEPS ishot::runtime ishot::sim_sensor ishot::driver_io)
endif()
if(TARGET ishot::workflow_eval)
  ishot_add_tests(workflow DEPS ishot::workflow_eval)
endif()
if(TARGET ishot::sim_world)
  ishot_add_tests(sim/world DEPS ishot::sim_world)
endif()
if(TARGET ishot::sim_sensor)
  ishot_add_tests(sim/sensor DEPS ishot::sim_sensor)
endif()
if(TARGET ishot::sim_scenario)
  ishot_add_tests(sim/scenario DEPS ishot::sim_scenario)
endif()

# Cross-checks against PCL (a reference, not a dependency): each tests/pcl/*_test.cpp its own
# executable. PCL's headers are SYSTEM so our warning flags do not apply to them.
if(PCL_FOUND AND ISHOT_PCL_CHECKS)
  file(GLOB pcl_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pcl/*_test.cpp)
  foreach(source ${pcl_test_sources})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_include_directories(${name} SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
    target_compile_definitions(${name} PRIVATE ${PCL_DEFINITIONS})
    target_link_libraries(${name} PRIVATE ishot_test_support ishot::localizer_features
                                          ${PCL_LIBRARIES})
    ishot_target_defaults(${name})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "ISHOT_BINARY_DIR=${PROJECT_BINARY_DIR}")
  endforeach()
endif()

# The CMake package from a clean install prefix. Not in the sanitizer or fuzz builds: their
# libraries need the sanitizer runtime, which a consumer does not link.
if(NOT ISHOT_SANITIZE AND NOT ISHOT_TSAN AND NOT ISHOT_FUZZ)
  set(python_check)
  if(TARGET ishot_python)
    set(python_check ${ISHOT_PYTHON_EXECUTABLE} ${ISHOT_PYTHON_INSTALL_DIR})
  endif()
  add_test(NAME Package.ConsumerBuildsAgainstACleanInstall
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/check.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_BINARY_DIR}/package-check ${python_check})
endif()

# The Python module's tests (tests/python, pytest), one ctest per file: the build's module first
# on the path, the build's `ishot` for the comparisons with the CLI.
if(TARGET ishot_python)
  execute_process(COMMAND ${ISHOT_PYTHON_EXECUTABLE} -c "import pytest" RESULT_VARIABLE has_pytest
                  OUTPUT_QUIET ERROR_QUIET)
  if(has_pytest EQUAL 0)
    file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
    foreach(test_file ${python_tests})
      get_filename_component(name ${test_file} NAME_WE)
      add_test(NAME Python.${name}
               COMMAND ${ISHOT_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test_file})
      set_tests_properties(Python.${name} PROPERTIES ENVIRONMENT
        "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;ISHOT_BINARY_DIR=${PROJECT_BINARY_DIR};ISHOT_SHARED_DATA_DEFAULT=${ISHOT_SHARED_DATA}")
    endforeach()
  else()
    message(WARNING "${ISHOT_PYTHON_EXECUTABLE} has no pytest: the Python module's tests are not "
                    "registered (apt-get install python3-pytest)")
  endif()
endif()
