# report/: pictures for humans: an RGB image written as PNG, a small line chart (precision-recall
# curves, calibration plots) and a stacked bar chart (time profiles). libpng is private: <png.h>
# never appears in a header.
find_package(PNG REQUIRED)
ishot_library(report
  SOURCES png.cpp draw.cpp line_plot.cpp bar_chart.cpp top_down.cpp
  PRIVATE_DEPS PNG::PNG)
