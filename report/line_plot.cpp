#include "report/line_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>

#include "report/draw.hpp"

namespace ishot::report {

namespace {

using draw::fill_rect;

// A thick segment between pixel positions, painted only inside `frame` (the plot area).
void segment(Image& image, const PlotFrame& frame, double x0, double y0, double x1, double y1,
             int thick, Rgb colour) {
  const double len = std::hypot(x1 - x0, y1 - y0);
  const int steps = std::max(1, static_cast<int>(std::ceil(len * 2.0)));
  for (int s = 0; s <= steps; ++s) {
    const double f = static_cast<double>(s) / steps;
    const int cx = static_cast<int>(std::lround(x0 + f * (x1 - x0))) - thick / 2;
    const int cy = static_cast<int>(std::lround(y0 + f * (y1 - y0))) - thick / 2;
    for (int dy = 0; dy < thick; ++dy) {
      for (int dx = 0; dx < thick; ++dx) {
        const int x = cx + dx, y = cy + dy;
        if (x < frame.left_px || x > frame.right_px || y < frame.top_px || y > frame.bottom_px) {
          continue;
        }
        image.set(x, y, colour);
      }
    }
  }
}

// Liang-Barsky clipping of a data-space segment to the axis box; false when it lies outside.
bool clip(const PlotFrame& f, std::array<double, 2>& a, std::array<double, 2>& b) noexcept {
  double t0 = 0.0, t1 = 1.0;
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const std::array<double, 4> p{-dx, dx, -dy, dy};
  const std::array<double, 4> q{a[0] - f.x_min, f.x_max - a[0], a[1] - f.y_min, f.y_max - a[1]};
  for (int k = 0; k < 4; ++k) {
    if (p[k] == 0.0) {
      if (q[k] < 0.0) return false;
      continue;
    }
    const double t = q[k] / p[k];
    if (p[k] < 0.0) {
      t0 = std::max(t0, t);
    } else {
      t1 = std::min(t1, t);
    }
  }
  if (t0 > t1) return false;
  const std::array<double, 2> start{a[0] + t0 * dx, a[1] + t0 * dy};
  b = {a[0] + t1 * dx, a[1] + t1 * dy};
  a = start;
  return true;
}

std::string tick_label(double v, int decimals) { return draw::number_label(v, decimals); }

std::vector<double> ticks(const PlotAxis& axis) {
  std::vector<double> out;
  const double span = axis.max - axis.min;
  const auto n = static_cast<int>(std::floor(span / axis.tick_step + 1e-9));
  for (int k = 0; k <= n; ++k) out.push_back(axis.min + k * axis.tick_step);
  return out;
}

void validate_axis(const PlotAxis& axis, const char* name) {
  const std::string prefix = std::string("line plot: axis ") + name + ": ";
  if (!std::isfinite(axis.min) || !std::isfinite(axis.max) || !(axis.max > axis.min)) {
    throw LinePlotError(prefix + "max must be finite and greater than min");
  }
  if (!std::isfinite(axis.tick_step) || !(axis.tick_step > 0.0) ||
      (axis.max - axis.min) / axis.tick_step > 100.0) {
    throw LinePlotError(prefix + "tick_step must be > 0 and give at most 100 ticks");
  }
  if (axis.tick_decimals < 0 || axis.tick_decimals > 6) {
    throw LinePlotError(prefix + "tick_decimals must be 0..6");
  }
}

void validate(const LinePlotConfig& c) {
  if (c.width_px < 200 || c.width_px > 8000 || c.height_px < 150 || c.height_px > 8000) {
    throw LinePlotError("line plot: size must be 200..8000 x 150..8000 px");
  }
  if (c.line_width_px < 1 || c.line_width_px > 10) {
    throw LinePlotError("line plot: line_width_px must be 1..10");
  }
  if (c.marker_size_px < 0 || c.marker_size_px > 20) {
    throw LinePlotError("line plot: marker_size_px must be 0..20");
  }
  if (c.font_scale < 1 || c.font_scale > 4)
    throw LinePlotError("line plot: font_scale must be 1..4");
  validate_axis(c.x, "x");
  validate_axis(c.y, "y");
}

int max_label_width(const PlotAxis& axis, int scale) {
  int w = 0;
  for (const double v : ticks(axis)) {
    w = std::max(w, text_width_px(tick_label(v, axis.tick_decimals), scale));
  }
  return w;
}

}  // namespace

double PlotFrame::px(double x) const noexcept {
  return left_px + (x - x_min) / (x_max - x_min) * (right_px - left_px);
}
double PlotFrame::py(double y) const noexcept {
  return bottom_px - (y - y_min) / (y_max - y_min) * (bottom_px - top_px);
}

Rgb palette_colour(int k) noexcept {
  // The paper's Fig. 7 colours (tikz mycolor1..7, MATLAB's lines() palette), times 255.
  static constexpr std::array<Rgb, 7> kPalette{{{0, 114, 189},
                                                {217, 83, 25},
                                                {237, 177, 32},
                                                {126, 47, 142},
                                                {119, 172, 48},
                                                {77, 190, 238},
                                                {162, 20, 47}}};
  const int n = static_cast<int>(kPalette.size());
  return kPalette[static_cast<std::size_t>(((k % n) + n) % n)];
}

int text_width_px(std::string_view text, int scale) noexcept {
  return draw::text_width_px(text, scale);
}
int text_height_px(int scale) noexcept { return draw::text_height_px(scale); }

void draw_text(Image& image, int x_px, int y_px, std::string_view text, int scale, Rgb colour) {
  draw::text(image, x_px, y_px, text, scale, colour);
}

PlotFrame plot_frame(const LinePlotConfig& config) {
  validate(config);
  const int s = config.font_scale;
  const int gap = 4 * s;  // between tick labels, titles and the frame
  const int th = text_height_px(s);
  PlotFrame f;
  f.left_px = gap + (config.y.title.empty() ? 0 : th + gap) + max_label_width(config.y, s) + gap +
              3 * s;  // tick marks
  f.right_px =
      config.width_px - 1 -
      std::max(gap, text_width_px(tick_label(config.x.max, config.x.tick_decimals), s) / 2 + gap);
  f.top_px = gap + (config.title.empty() ? th / 2 : th + gap);
  f.bottom_px =
      config.height_px - 1 - (gap + 3 * s + th + gap + (config.x.title.empty() ? 0 : th + gap));
  if (f.right_px - f.left_px < 50 || f.bottom_px - f.top_px < 50) {
    throw LinePlotError("line plot: the image is too small for its labels (plot area < 50 px)");
  }
  f.x_min = config.x.min;
  f.x_max = config.x.max;
  f.y_min = config.y.min;
  f.y_max = config.y.max;
  return f;
}

Image render_line_plot(const LinePlotConfig& config, std::span<const Series> series) {
  const PlotFrame f = plot_frame(config);
  const int s = config.font_scale;
  const int gap = 4 * s;
  const int th = text_height_px(s);
  const Rgb black{0, 0, 0}, grid{225, 225, 225}, white{255, 255, 255};
  Image image(config.width_px, config.height_px, white);

  // Grid lines and ticks with labels.
  for (const double v : ticks(config.x)) {
    const int x = static_cast<int>(std::lround(f.px(v)));
    fill_rect(image, x, f.top_px, x, f.bottom_px, grid);
    fill_rect(image, x, f.bottom_px, x, f.bottom_px + 3 * s, black);
    const std::string label = tick_label(v, config.x.tick_decimals);
    draw_text(image, x - text_width_px(label, s) / 2, f.bottom_px + 3 * s + gap, label, s, black);
  }
  for (const double v : ticks(config.y)) {
    const int y = static_cast<int>(std::lround(f.py(v)));
    fill_rect(image, f.left_px, y, f.right_px, y, grid);
    fill_rect(image, f.left_px - 3 * s, y, f.left_px, y, black);
    const std::string label = tick_label(v, config.y.tick_decimals);
    draw_text(image, f.left_px - 3 * s - gap - text_width_px(label, s), y - th / 2, label, s,
              black);
  }
  // Frame: the two axes drawn like the paper's (axis lines on the left and bottom).
  fill_rect(image, f.left_px, f.bottom_px, f.right_px, f.bottom_px, black);
  fill_rect(image, f.left_px, f.top_px, f.left_px, f.bottom_px, black);

  // Titles.
  if (!config.title.empty()) {
    draw_text(image, (f.left_px + f.right_px - text_width_px(config.title, s)) / 2, gap,
              config.title, s, black);
  }
  if (!config.x.title.empty()) {
    draw_text(image, (f.left_px + f.right_px - text_width_px(config.x.title, s)) / 2,
              config.height_px - gap - th, config.x.title, s, black);
  }
  if (!config.y.title.empty()) {
    draw::text_up(image, gap, (f.top_px + f.bottom_px + text_width_px(config.y.title, s)) / 2,
                  config.y.title, s, black);
  }

  // Series: polylines through the finite points (clipped to the axes), then markers.
  for (const Series& line : series) {
    std::optional<std::array<double, 2>> previous;
    for (const auto& p : line.points) {
      if (!std::isfinite(p[0]) || !std::isfinite(p[1])) {
        previous.reset();
        continue;
      }
      if (previous) {
        auto a = *previous, b = p;
        if (clip(f, a, b)) {
          segment(image, f, f.px(a[0]), f.py(a[1]), f.px(b[0]), f.py(b[1]), config.line_width_px,
                  line.colour);
        }
      }
      previous = p;
    }
    if (config.marker_size_px > 0) {
      const int half = config.marker_size_px / 2;
      for (const auto& p : line.points) {
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || p[0] < f.x_min || p[0] > f.x_max ||
            p[1] < f.y_min || p[1] > f.y_max) {
          continue;
        }
        const int cx = static_cast<int>(std::lround(f.px(p[0])));
        const int cy = static_cast<int>(std::lround(f.py(p[1])));
        fill_rect(image, cx - half, cy - half, cx - half + config.marker_size_px - 1,
                  cy - half + config.marker_size_px - 1, line.colour);
      }
    }
  }

  // Legend: a white box with a border, one row per labelled series.
  if (config.legend != LegendCorner::kNone && !series.empty()) {
    const int sample = 8 * s * 2;  // length of the colour sample line
    int text_w = 0;
    for (const Series& line : series) text_w = std::max(text_w, text_width_px(line.label, s));
    const int row_h = th + gap;
    const int box_w = gap + sample + gap + text_w + gap;
    const int box_h = gap + static_cast<int>(series.size()) * row_h;
    const bool right =
        config.legend == LegendCorner::kTopRight || config.legend == LegendCorner::kBottomRight;
    const bool top =
        config.legend == LegendCorner::kTopRight || config.legend == LegendCorner::kTopLeft;
    const int x0 = right ? f.right_px - gap - box_w : f.left_px + gap;
    const int y0 = top ? f.top_px + gap : f.bottom_px - gap - box_h;
    fill_rect(image, x0, y0, x0 + box_w, y0 + box_h, white);
    fill_rect(image, x0, y0, x0 + box_w, y0, black);
    fill_rect(image, x0, y0 + box_h, x0 + box_w, y0 + box_h, black);
    fill_rect(image, x0, y0, x0, y0 + box_h, black);
    fill_rect(image, x0 + box_w, y0, x0 + box_w, y0 + box_h, black);
    for (std::size_t k = 0; k < series.size(); ++k) {
      const int y = y0 + gap + static_cast<int>(k) * row_h;
      const int mid = y + th / 2;
      fill_rect(image, x0 + gap, mid - config.line_width_px / 2, x0 + gap + sample,
                mid - config.line_width_px / 2 + config.line_width_px - 1, series[k].colour);
      draw_text(image, x0 + gap + sample + gap, y, series[k].label, s, black);
    }
  }
  return image;
}

void write_line_plot_png(const std::filesystem::path& path, const LinePlotConfig& config,
                         std::span<const Series> series) {
  write_png(path, render_line_plot(config, series));
}

}  // namespace ishot::report
