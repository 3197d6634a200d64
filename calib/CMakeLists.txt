# calib/: sensor-to-vehicle geometry and intensity models: the mount model, trajectories (TUM),
# the per-beam intensity LUT, and the calibrations that estimate them.
find_package(Eigen3 REQUIRED NO_MODULE)
file(GLOB CALIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(calib
  SOURCES ${CALIB_SOURCES}
  DEPS ishot::platform Eigen3::Eigen
  PRIVATE_DEPS ishot::report)  # intensity_plot.cpp writes its PNG through report/
