# sim/: the site simulator. world/ builds a seeded site and casts rays into it; sensor/ turns a
# scene into the exact bytes a VLP-16 on a spinning mount would send, and writes recordings.
find_package(Eigen3 REQUIRED NO_MODULE)
file(GLOB SIM_WORLD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/world/*.cpp)
if(NOT SIM_WORLD_SOURCES)
  return()  # nothing to build yet
endif()
ishot_library(sim_world
  SOURCES ${SIM_WORLD_SOURCES}
  DEPS ishot::platform Eigen3::Eigen
  PRIVATE_DEPS ishot::report)  # render.cpp writes its PNG through report/
file(GLOB SIM_SENSOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sensor/*.cpp)
if(NOT SIM_SENSOR_SOURCES)
  return()
endif()
ishot_library(sim_sensor
  SOURCES ${SIM_SENSOR_SOURCES}
  DEPS ishot::sim_world ishot::calib ishot::config ishot::driver_io ishot::platform Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp)

file(GLOB SIM_SCENARIO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scenario/*.cpp)
ishot_library(sim_scenario
  SOURCES ${SIM_SCENARIO_SOURCES}
  DEPS ishot::sim_sensor ishot::sim_world ishot::platform
  PRIVATE_DEPS yaml-cpp)
