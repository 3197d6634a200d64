#include "workflow/pictures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>
#include <utility>
#include <vector>

#include "report/top_down.hpp"

namespace ishot::workflow {

namespace {

using report::Rgb;

constexpr Rgb kPlace{200, 30, 30}, kPath{40, 150, 60}, kKeypoint{30, 90, 220};
constexpr Rgb kEstimate{220, 0, 200}, kTruth{0, 170, 80}, kTop{240, 140, 0}, kText{0, 0, 0};
constexpr Rgb kNearest{0, 70, 30};  // the place nearest the truth: darker than the scan drawn on it

// The ground plane: u, v on it, from the places' mean up axis (their base frames' z).
struct Ground {
  Eigen::Vector3d e_u = Eigen::Vector3d::UnitX(), e_v = Eigen::Vector3d::UnitY();
  [[nodiscard]] Eigen::Vector2d uv(const Eigen::Vector3d& p) const {
    return {e_u.dot(p), e_v.dot(p)};
  }
};

Ground ground_of(const localizer::PlaceDbView& db) {
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (std::size_t p = 0; p < db.place_count(); ++p) up += db.T_world_base(p).linear().col(2);
  Ground g;
  if (!(up.norm() > 1e-9)) return g;  // no places: the world's own x, y
  up.normalize();
  // u: world x projected onto the plane (world y when up lies near x), so a z-up map keeps x, y.
  const Eigen::Vector3d a =
      std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  g.e_u = (a - a.dot(up) * up).normalized();
  g.e_v = up.cross(g.e_u);
  return g;
}

// Grey for an intensity between the 2nd and 98th percentile of `values`: bright = high.
struct Shade {
  float low = 0.0f, high = 1.0f;
  explicit Shade(std::vector<float> values) {
    std::erase_if(values, [](float v) { return !std::isfinite(v); });
    if (values.empty()) return;
    const auto at = [&](double q) {
      auto it =
          values.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(values.size() - 1));
      std::nth_element(values.begin(), it, values.end());
      return *it;
    };
    low = at(0.02);
    high = std::max(at(0.98), low + 1e-6f);
  }
  [[nodiscard]] Rgb operator()(float v) const {
    const float t = std::clamp((v - low) / (high - low), 0.0f, 1.0f);
    const auto g = static_cast<uint8_t>(std::lround(225.0f - 135.0f * t));  // dark = bright return
    return {g, g, g};
  }
};

struct Window {
  double u_min = 1e300, u_max = -1e300, v_min = 1e300, v_max = -1e300;
  void add(const Eigen::Vector2d& p, double pad) {
    u_min = std::min(u_min, p.x() - pad);
    u_max = std::max(u_max, p.x() + pad);
    v_min = std::min(v_min, p.y() - pad);
    v_max = std::max(v_max, p.y() + pad);
  }
  [[nodiscard]] bool contains(const Eigen::Vector2d& p) const {
    return p.x() >= u_min && p.x() <= u_max && p.y() >= v_min && p.y() <= v_max;
  }
  [[nodiscard]] report::TopDownConfig config(const PictureConfig& c, int legend_rows) const {
    report::TopDownConfig t;
    t.u_min_m = u_min;
    t.u_max_m = std::max(u_max, u_min + 1.0);
    t.v_min_m = v_min;
    t.v_max_m = std::max(v_max, v_min + 1.0);
    const double side_m = std::max(t.u_max_m - t.u_min_m, t.v_max_m - t.v_min_m);
    t.px_per_m = c.px_per_m > 0.0 ? c.px_per_m : std::clamp(900.0 / side_m, 1.0, 20.0);
    t.max_side_px = c.max_side_px;
    t.legend_rows = legend_rows;
    return t;
  }
};

void draw_voxels(report::TopDownImage& image, const localizer::PlaceDbView& db, const Ground& g,
                 const Window& window) {
  const Shade shade({db.voxel_intensity.begin(), db.voxel_intensity.end()});
  for (std::size_t i = 0; i < db.voxel_count(); ++i) {
    const Eigen::Vector2d p = g.uv({db.voxel_x[i], db.voxel_y[i], db.voxel_z[i]});
    if (window.contains(p)) image.dot(p.x(), p.y(), shade(db.voxel_intensity[i]), 2);
  }
}

void draw_scan(report::TopDownImage& image, const localizer::Cloud& scan,
               const Eigen::Isometry3d& T, const Ground& g, Rgb colour, std::size_t max_points) {
  const std::size_t stride = std::max<std::size_t>(1, (scan.size() + max_points - 1) / max_points);
  for (std::size_t i = 0; i < scan.size(); i += stride) {
    const Eigen::Vector3d p = T * scan.point(i).cast<double>();
    if (p.allFinite()) image.dot(g.uv(p).x(), g.uv(p).y(), colour, 2);
  }
}

std::string format(const char* pattern, double a, double b = 0, double c = 0) {
  char text[160];
  std::snprintf(text, sizeof text, pattern, a, b, c);
  return text;
}

}  // namespace

void write_map_picture(const localizer::PlaceDbView& db, const std::filesystem::path& out,
                       const std::string& title, const PictureConfig& config) {
  const Ground g = ground_of(db);
  Window window;
  for (std::size_t i = 0; i < db.voxel_count(); ++i) {
    window.add(g.uv({db.voxel_x[i], db.voxel_y[i], db.voxel_z[i]}), 5.0);
  }
  for (std::size_t p = 0; p < db.place_count(); ++p) {
    window.add(g.uv(db.T_world_base(p).translation()), 5.0);
  }
  if (window.u_min > window.u_max) window.add(Eigen::Vector2d::Zero(), 10.0);  // an empty map
  report::TopDownImage image(window.config(config, 4));
  draw_voxels(image, db, g, window);
  for (std::size_t k = 0; k < db.keypoint_count(); ++k) {
    const Eigen::Vector2d p = g.uv({db.keypoint_x[k], db.keypoint_y[k], db.keypoint_z[k]});
    image.dot(p.x(), p.y(), kKeypoint, 3);
  }
  for (std::size_t p = 1; p < db.place_count(); ++p) {
    const Eigen::Vector2d a = g.uv(db.T_world_base(p - 1).translation());
    const Eigen::Vector2d b = g.uv(db.T_world_base(p).translation());
    image.line(a.x(), a.y(), b.x(), b.y(), 2, kPath);
  }
  std::vector<std::pair<double, double>> labelled;  // a label only 40 px from every other
  for (std::size_t p = 0; p < db.place_count(); ++p) {
    const Eigen::Vector2d c = g.uv(db.T_world_base(p).translation());
    image.ring(c.x(), c.y(), 5.0, 2, kPlace);
    // A named pair, not a structured binding: clang 14 (the fuzz build) cannot capture those.
    const std::pair<double, double> at = image.pixel(c.x(), c.y());
    if (std::none_of(labelled.begin(), labelled.end(), [&at](const auto& l) {
          return std::hypot(l.first - at.first, l.second - at.second) < 40.0;
        })) {
      labelled.push_back(at);
      image.label(c.x(), c.y(), std::to_string(db.place_id[p]), kPlace, 10.0);
    }
  }
  image.title(title);
  image.scale_bar();
  const std::pair<Rgb, std::string> legend[] = {
      {{110, 110, 110},
       "MAP VOXELS, DARKER = BRIGHTER RETURN (" + std::to_string(db.voxel_count()) + ")"},
      {kKeypoint, "KEYPOINTS (" + std::to_string(db.keypoint_count()) + ")"},
      {kPlace, "PLACE CENTRES, SOME WITH IDS (" + std::to_string(db.place_count()) + ")"},
      {kPath, "PATH THROUGH THE PLACES IN ID ORDER"}};
  image.legend(legend);
  image.write_png(out);
}

void write_localize_picture(const localizer::PlaceDbView& db, const localizer::Cloud& scan,
                            const localizer::LocalizeResult& r,
                            const std::optional<Eigen::Isometry3d>& truth,
                            const std::filesystem::path& out, const std::string& title,
                            const PictureConfig& config) {
  const Ground g = ground_of(db);
  std::vector<std::size_t> top;  // place indices of the vote's top places
  for (int i = 0; i < r.top_place_count; ++i) {
    const auto it =
        std::lower_bound(db.place_id.begin(), db.place_id.end(), r.top_places[i].place_id);
    if (it != db.place_id.end() && *it == r.top_places[i].place_id) {
      top.push_back(static_cast<std::size_t>(it - db.place_id.begin()));
    }
  }
  Window window;
  const double pad = config.view_radius_m;
  if (r.success) window.add(g.uv(r.T_map_base.translation()), pad);
  if (truth) window.add(g.uv(truth->translation()), pad);
  for (const std::size_t p : top) window.add(g.uv(db.T_world_base(p).translation()), pad);
  if (window.u_min > window.u_max) window.add(Eigen::Vector2d::Zero(), pad);  // nothing to show
  report::TopDownImage image(window.config(config, 6));
  draw_voxels(image, db, g, window);
  std::vector<std::pair<double, double>> labelled;  // label anchors so far [px]
  for (std::size_t k = 0; k < top.size(); ++k) {
    const Eigen::Vector2d c = g.uv(db.T_world_base(top[k]).translation());
    const double p = r.top_places[k].probability;
    const double radius_px = 6.0 + 40.0 * std::sqrt(std::clamp(p, 0.0, 1.0));
    image.ring(c.x(), c.y(), radius_px, 3, kTop);
    // Places close together: each label one line below those already near it.
    const auto [x, y] = image.pixel(c.x(), c.y());
    double dy_px = 0.0;
    for (const auto& [lx, ly] : labelled) {
      if (std::abs(lx - x) < 120.0 && std::abs(ly + dy_px - y) < 18.0) dy_px += 18.0;
    }
    labelled.emplace_back(x, y + dy_px);
    image.label(c.x(), c.y(), format("%.0f P=%.2f", r.top_places[k].place_id, p), kTop,
                radius_px + 6.0, dy_px);
  }
  std::string truth_text = "NO TRUTH GIVEN";
  if (truth) {
    draw_scan(image, scan, *truth, g, kTruth, config.max_scan_points);
    const Eigen::Vector2d t = g.uv(truth->translation());
    image.cross(t.x(), t.y(), 9, 3, kTruth);
    truth_text = "SCAN AT THE TRUE POSE";
    // The map's place nearest the truth: was the right place there to be voted for?
    std::size_t nearest = 0;
    double nearest_m = 1e300;
    for (std::size_t p = 0; p < db.place_count(); ++p) {
      const double d = (db.T_world_base(p).translation() - truth->translation()).norm();
      if (d < nearest_m) std::tie(nearest, nearest_m) = std::pair{p, d};
    }
    if (db.place_count() > 0) {
      const Eigen::Vector2d c = g.uv(db.T_world_base(nearest).translation());
      image.ring(c.x(), c.y(), 10.0, 4, kNearest);
      truth_text += format(", NEAREST PLACE %.0f (DARK RING) %.1f M FROM IT", db.place_id[nearest],
                           nearest_m);
    }
  }
  if (r.success) {
    draw_scan(image, scan, r.T_map_base, g, kEstimate, config.max_scan_points);
    const Eigen::Vector2d e = g.uv(r.T_map_base.translation());
    image.cross(e.x(), e.y(), 9, 3, kEstimate);
  }
  image.title(title);
  image.scale_bar();
  std::string status = r.success ? "LOCALIZED AT PLACE " + std::to_string(r.place_id)
                                 : std::string("NOT LOCALIZED: ") + localizer::to_string(r.status);
  if (r.success && truth) {
    const double error_m = (r.T_map_base.translation() - truth->translation()).norm();
    status += format(", %.2f M FROM THE TRUTH", error_m);
  }
  const localizer::Refusals& f = r.refused;
  const std::pair<Rgb, std::string> legend[] = {
      {kEstimate, status + (r.success ? " (SCAN AT THE ACCEPTED POSE)" : "")},
      {kTruth, truth_text},
      {kTop, format("VOTE: TOP PLACES, RING SIZED BY POSTERIOR, %.0f KEYPOINTS, %.0f DESCRIBED",
                    r.keypoints, r.described)},
      {kText, format("ICP RESIDUAL %.4f M2, FITNESS %.3f M2, FREE SPACE %.1f %%", r.icp_residual_m2,
                     r.icp_fitness_m2, 100.0 * r.free_space_violation)},
      {kText, format("TRIED %.0f PLACES, REFUSED BY: NO START %.0f, PROBE %.0f,",
                     r.candidates_tried, f.no_start, f.probe)},
      {kText,
       format("ICP %.0f, RESIDUAL %.0f, DEGENERATE %.0f, ", f.icp, f.residual, f.degenerate) +
           format("FREE SPACE %.0f", f.free_space)}};
  image.legend(legend);
  image.write_png(out);
}

}  // namespace ishot::workflow
