# The one `ishot` executable: each subcommand lives in its own cmd_*.cpp and only wires libraries.
file(GLOB TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(ishot ${TOOL_SOURCES})
target_include_directories(ishot PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(ishot PRIVATE ishot::sim_scenario ishot::calib ishot::config ishot::driver_io ishot::driver_decode ishot::platform CLI11::CLI11
  ishot::localizer_eval ishot::localizer_places ishot::localizer_match ishot::localizer_features ishot::report)
ishot_target_defaults(ishot)
target_link_libraries(ishot PRIVATE ishot::localizer_place_db)
target_link_libraries(ishot PRIVATE ishot::localizer_localize)
if(TARGET ishot::pipeline)
  target_link_libraries(ishot PRIVATE ishot::pipeline)
endif()
target_link_libraries(ishot PRIVATE ishot::localizer_voting)
target_link_libraries(ishot PRIVATE ishot::runtime ishot::version ishot::workflow ishot::workflow_eval
                                    nlohmann_json::nlohmann_json)
target_link_libraries(ishot PRIVATE ishot::localizer_baselines)
