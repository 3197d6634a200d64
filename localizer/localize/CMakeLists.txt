# localizer/localize: the product's two ends: the place database built from map places
# (map_builder) and the global localization of one scan against it (localizer: voting,
# verification, ICP; paper Sec. IV). Pure computation on the caller's worker pool.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB LOCALIZE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_localize
  SOURCES ${LOCALIZE_SOURCES}
  DEPS ishot::localizer_features ishot::localizer_places ishot::localizer_match
       ishot::localizer_place_db ishot::localizer_verify ishot::localizer_icp
       ishot::localizer_voting ishot::platform Eigen3::Eigen)
