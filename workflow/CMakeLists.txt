# workflow/: the jobs that the CLI (tools/), the Python module (python/) and the benchmarks share,
# above the libraries: reading scan sets and cloud/pose files, assembling a scan into the
# localizer's input, building a map from posed clouds, setting up a localizer from its files, and
# the JSON reports of a capture and of a localization.
file(GLOB WORKFLOW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(workflow
  SOURCES ${WORKFLOW_SOURCES}
  DEPS ishot::pipeline ishot::localizer_localize ishot::localizer_voting ishot::localizer_places
       ishot::localizer_place_db ishot::driver_io ishot::config ishot::calib ishot::platform
       ishot::report
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
add_subdirectory(eval)
