#include "sim/world/render.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "report/png.hpp"

namespace ishot::sim {
namespace {

class Canvas {
 public:
  Canvas(int w, int h, double mpp, double size_y)
      : image_(w, h, {0, 0, 0}), mpp_(mpp), size_y_(size_y) {}
  void set(int x, int y, const std::array<uint8_t, 3>& c) { image_.set(x, y, c); }
  // World (x, y) to pixel coordinates, north up.
  [[nodiscard]] Eigen::Vector2d to_px(const Eigen::Vector2d& p) const {
    return {p.x() / mpp_, (size_y_ - p.y()) / mpp_};
  }
  void disc(const Eigen::Vector2d& c, double r, const std::array<uint8_t, 3>& rgb) {
    for (int y = static_cast<int>(std::floor(c.y() - r));
         y <= static_cast<int>(std::ceil(c.y() + r)); ++y)
      for (int x = static_cast<int>(std::floor(c.x() - r));
           x <= static_cast<int>(std::ceil(c.x() + r)); ++x)
        if (std::hypot(x + 0.5 - c.x(), y + 0.5 - c.y()) <= r) set(x, y, rgb);
  }
  void line(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int width,
            const std::array<uint8_t, 3>& rgb) {
    const double len = (b - a).norm();
    const int steps = std::max(1, static_cast<int>(std::ceil(len * 2.0)));
    for (int k = 0; k <= steps; ++k)
      disc(a + (b - a) * (static_cast<double>(k) / steps), 0.5 * width, rgb);
  }
  [[nodiscard]] const report::Image& image() const { return image_; }

 private:
  report::Image image_;
  double mpp_, size_y_;
};

}  // namespace

void render_top_down_png(const World& world, const std::filesystem::path& path,
                         double metres_per_pixel, const TopDownOverlays& overlays) {
  if (!(metres_per_pixel >= 0.02 && metres_per_pixel <= 20.0))
    throw RenderError("render_top_down_png: metres_per_pixel must be in [0.02, 20], got " +
                      std::to_string(metres_per_pixel));
  const WorldConfig& c = world.config();
  const int w = static_cast<int>(std::ceil(c.size_x_m / metres_per_pixel));
  const int h = static_cast<int>(std::ceil(c.size_y_m / metres_per_pixel));
  if (w > report::Image::kMaxSidePx || h > report::Image::kMaxSidePx)
    throw RenderError("render_top_down_png: " + std::to_string(w) + " x " + std::to_string(h) +
                      " px is too large (at most " + std::to_string(report::Image::kMaxSidePx) +
                      " a side); raise metres_per_pixel");
  Canvas canvas(w, h, metres_per_pixel, c.size_y_m);
  std::array<SurfaceHit, 1> hit;
  const double z0 = world.max_height_m() + 5.0;
  for (int py = 0; py < h; ++py)
    for (int px = 0; px < w; ++px) {
      Ray ray;
      ray.origin = {(px + 0.5) * metres_per_pixel, c.size_y_m - (py + 0.5) * metres_per_pixel, z0};
      ray.direction = -Eigen::Vector3d::UnitZ();
      ray.max_range_m = z0 + 1000.0;
      const auto key =
          static_cast<uint64_t>(py) * static_cast<uint64_t>(w) + static_cast<uint64_t>(px);
      if (world.cast(ray, key, hit) == 0) continue;
      if (hit[0].reflectivity > 1.0f) {
        canvas.set(px, py, {255, 220, 0});
        continue;
      }
      // Slight shading by the normal so roofs and walls read as shapes.
      const double shade = 0.8 + 0.2 * std::abs(static_cast<double>(hit[0].normal.z()));
      const auto g =
          static_cast<uint8_t>(std::clamp(255.0 * hit[0].reflectivity * shade, 0.0, 255.0));
      canvas.set(px, py, {g, g, g});
    }
  for (const auto& poly : overlays.polylines)
    for (std::size_t k = 1; k < poly.xy_m.size(); ++k)
      canvas.line(canvas.to_px(poly.xy_m[k - 1]), canvas.to_px(poly.xy_m[k]), poly.width_px,
                  poly.rgb);
  for (const auto& m : overlays.markers) canvas.disc(canvas.to_px(m.xy_m), m.radius_px, m.rgb);
  try {
    report::write_png(path, canvas.image());
  } catch (const report::PngError&) {
    throw RenderError("render_top_down_png: cannot write " + path.string());
  }
}

}  // namespace ishot::sim
