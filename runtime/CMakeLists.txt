# runtime/: the on-vehicle pipeline: fixed stage threads, lock-free handoffs of preallocated
# buffers, live UDP or pcap replay in, poses out (docs/runtime.md).
file(GLOB RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(runtime
  SOURCES ${RUNTIME_SOURCES}
  DEPS ishot::pipeline ishot::localizer_localize ishot::workflow ishot::config ishot::driver_io
       ishot::platform
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
