# report/: pictures for humans: an RGB image written as PNG and a small line chart (precision-recall
# curves, calibration plots). libpng is private: <png.h> never appears in a header.
find_package(PNG REQUIRED)
ishot_library(report
  SOURCES png.cpp line_plot.cpp
  PRIVATE_DEPS PNG::PNG)
