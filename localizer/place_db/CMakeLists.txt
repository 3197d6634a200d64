# localizer/place_db: the place database file (docs/place-db.md): header, section table, one
# CRC-32C-checked, 64-byte aligned section per array; copying and memory-mapped readers.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB PLACE_DB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_place_db
  SOURCES ${PLACE_DB_SOURCES}
  DEPS ishot::localizer_features ishot::platform Eigen3::Eigen)
