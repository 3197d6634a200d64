# localizer/voting: the voting-precision model of the paper (eq. 6, Fig. 4), its fit and its YAML
# file, and the probabilistic place voter (eq. 5, Sec. IV-E). Pure computation, no threads.
# The model YAML lives here, not in config/: it is this module's data artefact (written by
# fit-model, read by the voter), and config/ (linked by the driver-side tools) would otherwise
# depend on the whole localizer stack.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB VOTING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_voting
  SOURCES ${VOTING_SOURCES}
  DEPS ishot::localizer_match ishot::platform Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp ishot::report)  # model_plot.cpp draws Fig. 4 through report/
