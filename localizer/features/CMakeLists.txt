# localizer/features: voxel grid, normals, neighbour search, ISS-BR keypoints and the local
# descriptors (SHOT, ISHOT, FPFH, USC). Pure computation over caller-owned SoA arrays.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB FEATURES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_features
  SOURCES ${FEATURES_SOURCES}
  DEPS ishot::platform Eigen3::Eigen)
if(TARGET nanoflann::nanoflann)
  target_link_libraries(ishot_localizer_features PUBLIC nanoflann::nanoflann)
endif()
