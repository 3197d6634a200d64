# localizer/voting: the voting-precision model of the paper (eq. 6, Fig. 4), its fit, and the
# probabilistic place voter (eq. 5, Sec. IV-E). Pure computation, no threads. The model's YAML
# file is read and written by config/ (config/voting_model_yaml.hpp).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
file(GLOB VOTING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_voting
  SOURCES ${VOTING_SOURCES}
  DEPS ishot::localizer_match ishot::platform Eigen3::Eigen
  PRIVATE_DEPS ishot::report)  # model_plot.cpp draws Fig. 4 through report/
