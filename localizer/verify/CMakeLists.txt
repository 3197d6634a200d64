# localizer/verify: geometric verification of a place candidate (paper Sec. IV-F): SHOT
# correspondences between scan and place, geometric consistency grouping, a rigid transform from
# the best cluster. Pure computation on the caller's worker pool.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB VERIFY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_verify
  SOURCES ${VERIFY_SOURCES}
  DEPS ishot::localizer_features ishot::localizer_match ishot::platform Eigen3::Eigen)
