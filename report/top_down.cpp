#include "report/top_down.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "report/draw.hpp"

namespace ishot::report {

namespace {

int line_height_px(int font_scale) { return draw::text_height_px(font_scale) + 2 * font_scale + 2; }

// The 1-2-5 length [m] nearest below `target_m`.
double nice_length_m(double target_m) {
  const double decade = std::pow(10.0, std::floor(std::log10(target_m)));
  for (const double step : {5.0, 2.0, 1.0}) {
    if (step * decade <= target_m) return step * decade;
  }
  return decade;
}

Image make_image(const TopDownConfig& c, double px_per_m) {
  const double w = (c.u_max_m - c.u_min_m) * px_per_m, h = (c.v_max_m - c.v_min_m) * px_per_m;
  const int bottom = c.margin_px + c.legend_rows * line_height_px(c.font_scale);
  return Image(std::max(c.min_width_px, static_cast<int>(std::ceil(w)) + 2 * c.margin_px),
               static_cast<int>(std::ceil(h)) + c.margin_px + bottom, c.background);
}

double checked_scale(const TopDownConfig& c) {
  const double w = c.u_max_m - c.u_min_m, h = c.v_max_m - c.v_min_m;
  if (!(w > 0.0) || !(h > 0.0) || !std::isfinite(w) || !std::isfinite(h)) {
    throw TopDownError("top-down picture: the ground window must have a positive, finite size");
  }
  if (!(c.px_per_m > 0.0) || c.max_side_px < 16 || c.max_side_px > 8000 || c.margin_px < 0 ||
      c.font_scale < 1 || c.font_scale > 4 || c.legend_rows < 0 || c.legend_rows > 40) {
    throw TopDownError(
        "top-down picture: px_per_m > 0, max_side_px 16..8000, margin_px >= 0, "
        "font_scale 1..4, legend_rows 0..40");
  }
  return std::min(c.px_per_m, c.max_side_px / std::max(w, h));
}

}  // namespace

TopDownImage::TopDownImage(const TopDownConfig& config)
    : config_(config),
      px_per_m_(checked_scale(config)),
      map_w_px_(static_cast<int>(std::ceil((config.u_max_m - config.u_min_m) * px_per_m_))),
      map_h_px_(static_cast<int>(std::ceil((config.v_max_m - config.v_min_m) * px_per_m_))),
      image_(make_image(config, px_per_m_)) {}

std::pair<double, double> TopDownImage::pixel(double u_m, double v_m) const noexcept {
  return {config_.margin_px + (u_m - config_.u_min_m) * px_per_m_,
          config_.margin_px + (config_.v_max_m - v_m) * px_per_m_};
}

void TopDownImage::dot(double u_m, double v_m, Rgb colour, int size_px) {
  const auto [x, y] = pixel(u_m, v_m);
  const int x0 = static_cast<int>(std::floor(x)) - (size_px - 1) / 2;
  const int y0 = static_cast<int>(std::floor(y)) - (size_px - 1) / 2;
  draw::fill_rect(image_, x0, y0, x0 + size_px - 1, y0 + size_px - 1, colour);
}

void TopDownImage::disc(double u_m, double v_m, double radius_px, Rgb colour) {
  ring(u_m, v_m, radius_px, static_cast<int>(std::ceil(radius_px)) + 1, colour);
}

void TopDownImage::ring(double u_m, double v_m, double radius_px, int width_px, Rgb colour) {
  const auto [cx, cy] = pixel(u_m, v_m);
  const double outer = radius_px + 0.5 * width_px,
               inner = std::max(0.0, radius_px - 0.5 * width_px);
  const int r = static_cast<int>(std::ceil(outer));
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx) {
      const double d = std::hypot(dx, dy);
      if (d <= outer && d >= inner) {
        image_.set(static_cast<int>(std::lround(cx)) + dx, static_cast<int>(std::lround(cy)) + dy,
                   colour);
      }
    }
  }
}

void TopDownImage::line(double u0_m, double v0_m, double u1_m, double v1_m, int width_px,
                        Rgb colour) {
  const auto [x0, y0] = pixel(u0_m, v0_m);
  const auto [x1, y1] = pixel(u1_m, v1_m);
  const int steps = static_cast<int>(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0))));
  for (int i = 0; i <= steps; ++i) {
    const double t = steps > 0 ? static_cast<double>(i) / steps : 0.0;
    const int x = static_cast<int>(std::lround(x0 + t * (x1 - x0))) - (width_px - 1) / 2;
    const int y = static_cast<int>(std::lround(y0 + t * (y1 - y0))) - (width_px - 1) / 2;
    draw::fill_rect(image_, x, y, x + width_px - 1, y + width_px - 1, colour);
  }
}

void TopDownImage::cross(double u_m, double v_m, int half_px, int width_px, Rgb colour) {
  const double half_m = half_px / px_per_m_;
  line(u_m - half_m, v_m - half_m, u_m + half_m, v_m + half_m, width_px, colour);
  line(u_m - half_m, v_m + half_m, u_m + half_m, v_m - half_m, width_px, colour);
}

void TopDownImage::label(double u_m, double v_m, const std::string& text, Rgb colour, double gap_px,
                         double dy_px) {
  const auto [x, y] = pixel(u_m, v_m);
  draw::text(
      image_, static_cast<int>(std::lround(x + gap_px)),
      static_cast<int>(std::lround(y + dy_px)) - draw::text_height_px(config_.font_scale) / 2, text,
      config_.font_scale, colour);
}

void TopDownImage::title(const std::string& text) {
  const int y = std::max(0, (config_.margin_px - draw::text_height_px(config_.font_scale)) / 2);
  draw::text(image_, config_.margin_px, y, text, config_.font_scale, {0, 0, 0});
}

void TopDownImage::scale_bar() {
  const double length_m = nice_length_m(map_w_px_ / px_per_m_ / 5.0);
  const int length_px = static_cast<int>(std::lround(length_m * px_per_m_));
  const int x0 = config_.margin_px, y = config_.margin_px + map_h_px_ + config_.margin_px / 2;
  const int s = config_.font_scale;
  draw::fill_rect(image_, x0, y - s, x0 + length_px, y + s, {0, 0, 0});
  draw::fill_rect(image_, x0, y - 4 * s, x0 + s, y + 4 * s, {0, 0, 0});
  draw::fill_rect(image_, x0 + length_px - s, y - 4 * s, x0 + length_px, y + 4 * s, {0, 0, 0});
  char text[32];
  std::snprintf(text, sizeof text, "%g M", length_m);
  draw::text(image_, x0 + length_px + 4 * s, y - draw::text_height_px(s) / 2, text, s, {0, 0, 0});
}

void TopDownImage::legend(std::span<const std::pair<Rgb, std::string>> entries) {
  const int s = config_.font_scale, row = line_height_px(s);
  const int top = config_.margin_px + map_h_px_ + config_.margin_px;
  const std::size_t rows = std::min(entries.size(), static_cast<std::size_t>(config_.legend_rows));
  for (std::size_t i = 0; i < rows; ++i) {
    const int y = top + static_cast<int>(i) * row;
    const int h = draw::text_height_px(s);
    draw::fill_rect(image_, config_.margin_px, y, config_.margin_px + h - 1, y + h - 1,
                    entries[i].first);
    draw::text(image_, config_.margin_px + h + 3 * s, y, entries[i].second, s, {0, 0, 0});
  }
}

void TopDownImage::write_png(const std::filesystem::path& path) const {
  report::write_png(path, image_);
}

}  // namespace ishot::report
