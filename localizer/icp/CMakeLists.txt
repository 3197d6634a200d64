# localizer/icp: point-to-plane ICP, the fine registration of a scan against a candidate place
# (paper Sec. IV-F). Pure computation over caller-owned SoA clouds on a caller-owned pool.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB ICP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_icp
  SOURCES ${ICP_SOURCES}
  DEPS ishot::localizer_features ishot::platform Eigen3::Eigen)
