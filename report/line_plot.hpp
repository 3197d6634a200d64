#pragma once
// A small line chart, enough for precision-recall curves like the ISHOT paper's Fig. 7: a framed
// plot area with grid lines and ticks, tick labels and axis titles drawn by a built-in 5x7 pixel
// font (capitals, digits and . , - + % ( ) / : _ = < > ? [ ] *; lower case is drawn as capitals),
// one polyline (with optional square markers) per series, a legend box in a chosen corner.
// Data outside the axis ranges is clipped; non-finite points break a line. Setup-time code:
// allocates, single-threaded, throws LinePlotError for a bad config and PngError when writing.
#include <array>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "report/png.hpp"

namespace ishot::report {

class LinePlotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PlotAxis {
  std::string title;
  double min = 0.0;
  double max = 1.0;
  double tick_step = 0.1;  // a grid line and a labelled tick every step from min (<= 100 ticks)
  int tick_decimals = 1;   // digits after the decimal point in tick labels (0..6)
};

enum class LegendCorner { kTopRight, kTopLeft, kBottomRight, kBottomLeft, kNone };

struct LinePlotConfig {
  int width_px = 800;   // 200..8000
  int height_px = 560;  // 150..8000
  std::string title;
  PlotAxis x;
  PlotAxis y;
  int line_width_px = 2;   // 1..10
  int marker_size_px = 5;  // square marker side at each point; 0 = no markers
  int font_scale = 2;      // glyphs are 5x7 font pixels, each font_scale x font_scale px (1..4)
  LegendCorner legend = LegendCorner::kTopRight;
};

struct Series {
  std::string label;
  Rgb colour{0, 0, 0};
  std::vector<std::array<double, 2>> points;  // (x, y) in axis units, drawn in this order
};

// The plot area in pixels and the data-to-pixel mapping (for tests and overlays).
struct PlotFrame {
  int left_px = 0, top_px = 0, right_px = 0, bottom_px = 0;  // inclusive pixel bounds
  double x_min = 0.0, x_max = 1.0, y_min = 0.0, y_max = 1.0;
  [[nodiscard]] double px(double x) const noexcept;  // column of data x
  [[nodiscard]] double py(double y) const noexcept;  // row of data y (y grows upwards)
};

// The seven-colour palette of the paper's plots (MATLAB's default line colours); k wraps around.
[[nodiscard]] Rgb palette_colour(int k) noexcept;

[[nodiscard]] PlotFrame plot_frame(const LinePlotConfig& config);
[[nodiscard]] Image render_line_plot(const LinePlotConfig& config, std::span<const Series> series);
void write_line_plot_png(const std::filesystem::path& path, const LinePlotConfig& config,
                         std::span<const Series> series);

// The built-in font, for other pictures: text from its top-left corner, one line, no wrapping.
void draw_text(Image& image, int x_px, int y_px, std::string_view text, int scale, Rgb colour);
[[nodiscard]] int text_width_px(std::string_view text, int scale) noexcept;
[[nodiscard]] int text_height_px(int scale) noexcept;

}  // namespace ishot::report
