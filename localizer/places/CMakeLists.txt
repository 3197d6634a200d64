# localizer/places: the map cut into overlapping places along the trajectory (paper Sec. III-B).
# Knows poses and world-frame points only, never packets or files.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB PLACES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_places
  SOURCES ${PLACES_SOURCES}
  DEPS ishot::localizer_features ishot::platform Eigen3::Eigen)
