#pragma once
// A top-down picture of a site in metres: a ground-plane window (u right, v up on the page) drawn
// at a fixed scale into an Image, with dots, discs, rings, lines and crosses in ground
// coordinates, a scale bar in metres, a title and a legend in the built-in font. Knows nothing of
// maps or scans (workflow/pictures.hpp composes it). Setup-time code: allocates, single-threaded,
// throws TopDownError for a bad window and PngError when writing.
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "report/png.hpp"

namespace ishot::report {

class TopDownError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TopDownConfig {
  double u_min_m = 0.0, u_max_m = 100.0;  // the ground window [m]
  double v_min_m = 0.0, v_max_m = 100.0;
  double px_per_m = 4.0;   // lowered so that the longer side fits max_side_px
  int max_side_px = 2000;  // of the map area (the margin comes on top)
  int margin_px = 40;      // around the map area: title above, scale bar below
  int font_scale = 2;      // 5x7 font pixels, each font_scale x font_scale px
  int legend_rows = 6;     // text lines kept free under the scale bar for the legend
  int min_width_px = 960;  // the whole image at least this wide (the legend's lines)
  Rgb background{255, 255, 255};
};

class TopDownImage {
 public:
  explicit TopDownImage(const TopDownConfig& config);

  [[nodiscard]] double px_per_m() const noexcept { return px_per_m_; }
  // The pixel of ground point (u, v) [m] (column, row; v grows upwards on the page).
  [[nodiscard]] std::pair<double, double> pixel(double u_m, double v_m) const noexcept;

  void dot(double u_m, double v_m, Rgb colour, int size_px = 1);  // a square of size_px
  void disc(double u_m, double v_m, double radius_px, Rgb colour);
  void ring(double u_m, double v_m, double radius_px, int width_px, Rgb colour);
  void line(double u0_m, double v0_m, double u1_m, double v1_m, int width_px, Rgb colour);
  void cross(double u_m, double v_m, int half_px, int width_px, Rgb colour);
  // Text starting gap_px to the right of the point, vertically centred dy_px below it.
  void label(double u_m, double v_m, const std::string& text, Rgb colour, double gap_px = 8.0,
             double dy_px = 0.0);
  // The title above the map area; the scale bar (a 1-2-5 length near a fifth of the width,
  // labelled in m) and the legend (a swatch and a line of text each, at most legend_rows)
  // below it.
  void title(const std::string& text);
  void scale_bar();
  void legend(std::span<const std::pair<Rgb, std::string>> entries);

  [[nodiscard]] const Image& image() const noexcept { return image_; }
  void write_png(const std::filesystem::path& path) const;

 private:
  TopDownConfig config_;
  double px_per_m_;
  int map_w_px_, map_h_px_;
  Image image_;
};

}  // namespace ishot::report
