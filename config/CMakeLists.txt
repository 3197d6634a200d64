# config/: YAML files -> the config structs of the other modules, validated once at start-up;
# unknown keys are refused with a message naming the key.
file(GLOB CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(config
  SOURCES ${CONFIG_SOURCES}
  DEPS ishot::calib ishot::platform ishot::localizer_localize ishot::localizer_voting
  PRIVATE_DEPS yaml-cpp)
