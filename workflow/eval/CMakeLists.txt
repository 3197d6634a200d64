# workflow/eval: the evaluation harnesses behind `ishot eval-localization` and `eval-descriptors`,
# over localizer/eval: the queries with their ground truth, every pipeline run on them, and the
# tables, JSON, CSV and pictures of the results.
file(GLOB WORKFLOW_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ishot_library(workflow_eval
  SOURCES ${WORKFLOW_EVAL_SOURCES}
  DEPS ishot::workflow ishot::localizer_eval ishot::localizer_baselines ishot::localizer_match
       ishot::localizer_features ishot::platform
  PRIVATE_DEPS ishot::report nlohmann_json::nlohmann_json)
