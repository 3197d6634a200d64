# localizer/match: exact nearest-neighbour search of descriptor rows against a database of rows
# (the NNDR votes of the paper's Sec. III-C). Pure computation on the caller's worker pool.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB MATCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_match
  SOURCES ${MATCH_SOURCES}
  DEPS ishot::localizer_features ishot::platform Eigen3::Eigen)
