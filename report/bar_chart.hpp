#pragma once
// A horizontal stacked bar chart like the ISHOT paper's Fig. 8 (pgfplots `xbar stacked`, the
// per-stage time profile): one bar per row, top to bottom in the given order, labelled on the
// left; in each bar one segment per kind, left to right in kind order, its length proportional to
// its value and the value written on it when it fits; a value axis with grid lines and ticks from
// 0; a legend of th x th colour swatches (th = text_height_px(font_scale)) in columns below the
// axis. Values beyond value_max are clipped at the right edge. Setup-time code: allocates,
// single-threaded, throws BarChartError for bad input and PngError when writing.
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "report/png.hpp"

namespace ishot::report {

class BarChartError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct BarKind {  // one segment kind (a pipeline stage): legend label and fill colour
  std::string label;
  Rgb colour{0, 0, 0};  // kinds must have distinct colours
};

struct BarRow {
  std::string label;
  std::vector<double> values;  // one per kind, in `unit`, finite and >= 0 (0 draws no segment)
};

struct BarChartConfig {
  int width_px = 900;   // 300..8000
  int height_px = 360;  // 150..8000
  std::string title;
  std::string axis_title = "Time";  // drawn as "TIME (MS)" below the value axis
  std::string unit = "ms";
  double value_max = 0.0;  // right end of the axis; 0 = the largest row total rounded up
  double tick_step = 0.0;  // a grid line and tick every step from 0; 0 = about 5 ticks
  int value_decimals = 0;  // digits after the point in segment labels (0..6)
  bool show_values = true;
  int legend_columns = 2;  // at most; fewer when they do not fit the width (1..8)
  int font_scale = 2;      // as LinePlotConfig::font_scale (1..4)
};

// The layout, for tests and overlays. Row r's bar spans rows bar_top_px(r) .. + bar_height_px - 1;
// a segment from cumulative value a to b covers columns round(px(a)) .. round(px(b)) - 1.
struct BarChartFrame {
  int left_px = 0, top_px = 0, right_px = 0, bottom_px = 0;  // plot area, inclusive bounds
  double value_max = 1.0, tick_step = 0.2;
  int rows = 0, bar_height_px = 0;
  int legend_top_px = 0;  // the legend lies between here and the bottom of the image
  [[nodiscard]] double px(double value) const noexcept;  // column of a value (0 at left_px)
  [[nodiscard]] int bar_top_px(int row) const noexcept;
};

// Both validate everything and throw BarChartError naming the problem (no rows or kinds, a row
// whose value count differs from the kind count, a negative or non-finite value, repeated colours,
// a config out of range, an image too small for its labels).
[[nodiscard]] BarChartFrame bar_chart_frame(const BarChartConfig& config,
                                            std::span<const BarKind> kinds,
                                            std::span<const BarRow> rows);
[[nodiscard]] Image render_bar_chart(const BarChartConfig& config, std::span<const BarKind> kinds,
                                     std::span<const BarRow> rows);
void write_bar_chart_png(const std::filesystem::path& path, const BarChartConfig& config,
                         std::span<const BarKind> kinds, std::span<const BarRow> rows);

}  // namespace ishot::report
