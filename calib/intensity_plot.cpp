#include "calib/intensity_plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "report/png.hpp"

namespace ishot::calib {

namespace {

using Rgb = report::Rgb;

// 3x5 glyphs for '0'..'9' and '.', one row per 3-bit group (bit 2 = left column).
constexpr std::array<std::array<uint8_t, 5>, 11> kGlyphs{{
    {7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1},
    {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7},
    {0, 0, 0, 0, 2},
}};

class Canvas {
 public:
  Canvas(int w, int h) : image_(w, h, {255, 255, 255}) {}
  void set(int x, int y, Rgb c) { image_.set(x, y, c); }
  // Thick line; dashed lines skip every other `dash` pixels of length.
  void line(double x0, double y0, double x1, double y1, Rgb c, int thick, int dash, double& run) {
    const double len = std::hypot(x1 - x0, y1 - y0);
    const int steps = std::max(1, static_cast<int>(std::ceil(len * 2)));
    for (int s = 0; s <= steps; ++s) {
      const double f = static_cast<double>(s) / steps;
      const double d = run + f * len;
      if (dash > 0 && static_cast<int>(d / dash) % 2 == 1) continue;
      const int x = static_cast<int>(std::lround(x0 + f * (x1 - x0)));
      const int y = static_cast<int>(std::lround(y0 + f * (y1 - y0)));
      for (int dy = 0; dy < thick; ++dy) {
        for (int dx = 0; dx < thick; ++dx) set(x + dx - thick / 2, y + dy - thick / 2, c);
      }
    }
    run += len;
  }
  void text(int x, int y, const std::string& s, int scale, Rgb c) {
    for (const char ch : s) {
      const int g = ch == '.' ? 10 : ch - '0';
      if (g < 0 || g > 10) continue;
      for (int row = 0; row < 5; ++row) {
        for (int col = 0; col < 3; ++col) {
          if ((kGlyphs[g][row] >> (2 - col) & 1) == 0) continue;
          for (int k = 0; k < scale * scale; ++k) {
            set(x + col * scale + k % scale, y + row * scale + k / scale, c);
          }
        }
      }
      x += 4 * scale;
    }
  }
  [[nodiscard]] const report::Image& image() const { return image_; }

 private:
  report::Image image_;
};

// Distinct colours around the hue circle (HSV, S = 0.85, V = 0.8).
Rgb beam_colour(int beam, int beams) {
  const double h = 6.0 * beam / std::max(beams, 1);
  const double v = 0.8, s = 0.85;
  const double c = v * s, x = c * (1 - std::abs(std::fmod(h, 2.0) - 1)), m = v - c;
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0: r = c, g = x; break;
    case 1: r = x, g = c; break;
    case 2: g = c, b = x; break;
    case 3: g = x, b = c; break;
    case 4: r = x, b = c; break;
    default: r = c, b = x; break;
  }
  const auto u = [&](double f) { return static_cast<uint8_t>(std::lround(255 * (f + m))); };
  return {u(r), u(g), u(b)};
}

}  // namespace

void write_intensity_plot_png(const std::filesystem::path& path, const IntensityLut& lut,
                              const IntensityLut* truth, const IntensityPlotConfig& config) {
  if (config.width_px < 200 || config.height_px < 150 || config.width_px > 8000 ||
      config.height_px > 8000) {
    throw IntensityPlotError("write_intensity_plot_png: size must be 200..8000 x 150..8000 px");
  }
  if (config.x_max_raw < 10 || config.x_max_raw > 255) {
    throw IntensityPlotError("write_intensity_plot_png: x_max_raw must be 10..255");
  }
  if (lut.beams.empty()) throw IntensityPlotError("write_intensity_plot_png: empty table");
  Canvas canvas(config.width_px, config.height_px);
  const int left = 70, right = 20, top = 20, bottom = 50;
  const double pw = config.width_px - left - right, ph = config.height_px - top - bottom;
  const auto px = [&](double raw) { return left + raw / config.x_max_raw * pw; };
  const auto py = [&](double v) { return top + (1.0 - v / 1.05) * ph; };
  const Rgb grid{225, 225, 225}, black{0, 0, 0};
  double run = 0.0;
  for (int raw = 0; raw <= config.x_max_raw; raw += 10) {
    canvas.line(px(raw), py(0), px(raw), py(1.05), grid, 1, 0, run);
    canvas.line(px(raw), py(0), px(raw), py(0) + 6, black, 1, 0, run);
    const std::string label = std::to_string(raw);
    canvas.text(static_cast<int>(px(raw)) - static_cast<int>(label.size()) * 4, static_cast<int>(py(0)) + 12,
                label, 2, black);
  }
  for (int k = 0; k <= 10; ++k) {
    const double v = k / 10.0;
    canvas.line(px(0), py(v), px(config.x_max_raw), py(v), grid, 1, 0, run);
    canvas.line(px(0) - 6, py(v), px(0), py(v), black, 1, 0, run);
    char label[8];
    std::snprintf(label, sizeof label, "%.1f", v);
    canvas.text(left - 50, static_cast<int>(py(v)) - 5, label, 2, black);
  }
  canvas.line(px(0), py(0), px(config.x_max_raw), py(0), black, 2, 0, run);
  canvas.line(px(0), py(0), px(0), py(1.05), black, 2, 0, run);
  const int beams = static_cast<int>(lut.beams.size());
  const auto curve = [&](const IntensityLut& table, int b, Rgb colour, int thick, int dash) {
    double dash_run = 0.0;
    for (int raw = 0; raw < config.x_max_raw; ++raw) {
      canvas.line(px(raw), py(table.beams[b][raw]), px(raw + 1), py(table.beams[b][raw + 1]),
                  colour, thick, dash, dash_run);
    }
  };
  if (truth != nullptr) {
    for (int b = 0; b < std::min(beams, static_cast<int>(truth->beams.size())); ++b) {
      Rgb c = beam_colour(b, beams);
      for (auto& ch : c) ch = static_cast<uint8_t>((ch + 2 * 255) / 3);  // lighter
      curve(*truth, b, c, 2, 6);
    }
  }
  for (int b = 0; b < beams; ++b) curve(lut, b, beam_colour(b, beams), 2, 0);
  try {
    report::write_png(path, canvas.image());
  } catch (const report::PngError&) {
    throw IntensityPlotError(path.string() + ": cannot write the PNG");
  }
}

}  // namespace ishot::calib
