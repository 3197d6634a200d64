# localizer/eval: descriptor evaluation of the paper's Sec. IV-B: precision-recall sweeps over the
# NNDR tau, their AUC, and the CSV / PNG reports; the map coverage of a query at its true pose.
# Pure computation plus file writing.
file(GLOB EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(localizer_eval
  SOURCES ${EVAL_SOURCES}
  DEPS ishot::platform ishot::localizer_place_db ishot::localizer_features
  PRIVATE_DEPS ishot::report)
