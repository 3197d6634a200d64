#include "sim/scenario/site_changes.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sim/sensor/hash_random.hpp"

namespace ishot::sim {
namespace {

constexpr double kPi = std::numbers::pi;
// A removed box reaches this far beyond the object's footprint, below its base and above its
// top [m]: the object's own surfaces lie inside, its neighbours' (0.5 m and more away) do not.
constexpr double kRemovedMarginM = 0.15;
constexpr double kRemovedBelowM = 0.6;  // a container's base reaches below it on sloping ground
constexpr int kMaxRecasts = 24;         // removed surfaces one ray may pass through
constexpr double kStepM = 1e-3;         // past a removed surface before the ray goes on

// p in the box's frame: origin at its footprint centre, x along its yaw, z up from its base.
Eigen::Vector3d to_box(const RemovedBox& b, const Eigen::Vector3d& p) {
  const double c = std::cos(b.yaw_rad), s = std::sin(b.yaw_rad);
  const Eigen::Vector3d d = p - b.base_m;
  return {c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z()};
}

Eigen::Vector3d box_lo(const RemovedBox& b) {
  return {-0.5 * b.size_m.x() - kRemovedMarginM, -0.5 * b.size_m.y() - kRemovedMarginM,
          -kRemovedBelowM};
}
Eigen::Vector3d box_hi(const RemovedBox& b) {
  return {0.5 * b.size_m.x() + kRemovedMarginM, 0.5 * b.size_m.y() + kRemovedMarginM,
          b.size_m.z() + kRemovedMarginM};
}

bool inside(const RemovedBox& b, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = to_box(b, p), lo = box_lo(b), hi = box_hi(b);
  return (q.array() >= lo.array()).all() && (q.array() <= hi.array()).all();
}

// The ground's own surfaces (roads, yards, pads, grass) stay where an object was taken away.
bool ground_cover(uint8_t material) {
  return material <= static_cast<uint8_t>(Material::kRoadPaintWhite);
}

// Movable: vehicles, and containers on the ground (those stacked on one go with it).
bool movable(const World& world, const WorldObject& o) {
  if (o.type == ObjectType::kVehicle) return true;
  return o.type == ObjectType::kContainer &&
         o.position_m.z() <= world.ground_height_m(o.position_m.x(), o.position_m.y()) + 0.05;
}

RemovedBox removed_box(const WorldObject& o) { return {o.position_m, o.yaw_rad, o.size_m}; }

Occluder box_occluder(const World& world, const Eigen::Vector2d& at, double yaw,
                      const Eigen::Vector3d& size, Material material, uint64_t key) {
  Occluder o;
  o.shape = Occluder::Shape::kBox;
  o.base_m = {at.x(), at.y(), world.ground_height_m(at.x(), at.y())};
  o.yaw_rad = yaw;
  o.size_m = size;
  const MaterialInfo& info = material_info(material);
  o.reflectivity = static_cast<float>(
      std::clamp(info.reflectivity_mean + info.reflectivity_sd * normal01(key), 0.02, 0.95));
  o.material = static_cast<uint8_t>(material);
  return o;
}

// A free spot for a footprint of radius r, `lo`-`hi` m from `centre`, at least 2.5 m + r from
// the sensor at `sensor`; false when 50 tries find none.
bool free_spot(const World& world, const Eigen::Vector2d& centre, const Eigen::Vector2d& sensor,
               double lo, double hi, double r, uint64_t key, Eigen::Vector2d& out) {
  for (uint64_t attempt = 0; attempt < 50; ++attempt) {
    const uint64_t k = hash_key(key, attempt);
    const double bearing = uniform(hash_key(k, 1), -kPi, kPi);
    const Eigen::Vector2d p = centre + uniform(hash_key(k, 2), lo, hi) *
                                           Eigen::Vector2d(std::cos(bearing), std::sin(bearing));
    if ((p - sensor).norm() < 2.5 + r || !world.is_free(p.x(), p.y(), r)) continue;
    out = p;
    return true;
  }
  return false;
}

}  // namespace

RemovedScene::RemovedScene(const Scene& base, std::vector<RemovedBox> removed)
    : base_(base), removed_(std::move(removed)) {}

std::size_t RemovedScene::cast(const Ray& ray, uint64_t ray_key,
                               std::span<SurfaceHit> out) const noexcept {
  Ray r = ray;
  double travelled = 0.0;  // from ray.origin to r.origin
  std::size_t n = 0;
  for (int pass = 0; pass <= kMaxRecasts && n < out.size(); ++pass) {
    const std::size_t m = base_.cast(r, ray_key, out.subspan(n));
    const RemovedBox* through = nullptr;
    std::size_t kept = n;
    for (std::size_t i = n; i < n + m; ++i) {
      const SurfaceHit h = out[i];
      const Eigen::Vector3d p = r.origin + h.range_m * r.direction;
      for (const RemovedBox& b : removed_) {
        if (!ground_cover(h.material) && inside(b, p)) {
          through = &b;
          break;
        }
      }
      if (through != nullptr) {
        // Go on from just past this surface (the crossings before it are kept): the next may be
        // another of the object's own, or the ground under it, which the box reaches below.
        const double step = h.range_m + kStepM;
        r.origin += step * r.direction;
        r.max_range_m -= step;
        travelled += step;
        break;
      }
      out[kept] = h;
      out[kept].range_m += travelled;
      ++kept;
    }
    n = kept;
    if (through == nullptr || r.max_range_m <= 0.0 || pass == kMaxRecasts) return n;
  }
  return n;
}

SiteChanges draw_site_changes(const World& world, const Eigen::Vector2d& at,
                              const SiteChangeConfig& c, uint64_t key) {
  SiteChanges out;
  std::vector<const WorldObject*> near;
  for (const WorldObject& o : world.objects()) {
    if (movable(world, o) && (o.position_m.head<2>() - at).norm() <= c.view_m) near.push_back(&o);
  }
  const double share = uniform(hash_key(key, 1), c.changed_min, c.changed_max);
  for (std::size_t i = 0; i < near.size(); ++i) {
    const WorldObject& o = *near[i];
    const uint64_t k = hash_key(key, 2, i);
    if (uniform01(hash_key(k, 1)) >= share) continue;
    out.removed.push_back(removed_box(o));
    if (o.type == ObjectType::kContainer) {  // what is stacked on it goes too
      for (const WorldObject& above : world.objects()) {
        if (above.type == ObjectType::kContainer && above.position_m.z() > o.position_m.z() + 1.0 &&
            (above.position_m.head<2>() - o.position_m.head<2>()).norm() < 1.0) {
          out.removed.push_back(removed_box(above));
        }
      }
      continue;
    }
    if (uniform01(hash_key(k, 2)) >= c.moved_share) continue;
    // Moved: the same vehicle a few metres away, turned a little or the other way round.
    Eigen::Vector2d p;
    const double r = 0.5 * o.size_m.head<2>().norm();
    if (!free_spot(world, o.position_m.head<2>(), at, c.moved_min_m, c.moved_max_m, r,
                   hash_key(k, 3), p)) {
      continue;  // nowhere to go: it left
    }
    const double yaw = o.yaw_rad + (uniform01(hash_key(k, 4)) < 0.5 ? kPi : 0.0) +
                       uniform(hash_key(k, 5), -0.2, 0.2);
    out.added.push_back(box_occluder(world, p, yaw, o.size_m, o.material, hash_key(k, 6)));
    ++out.moved;
  }
  // New arrivals: as many as changed, vehicles and now and then a container.
  const int arrivals =
      std::max(1, static_cast<int>(std::lround(share * static_cast<double>(near.size()))));
  for (int i = 0; i < arrivals; ++i) {
    const uint64_t k = hash_key(key, 3, static_cast<uint64_t>(i));
    const bool container = uniform01(hash_key(k, 1)) < 0.25;
    const Eigen::Vector3d size = container ? Eigen::Vector3d(6.06, 2.44, 2.59)  // ISO 668 20 ft
                                           : Eigen::Vector3d(uniform(hash_key(k, 2), 4.5, 5.3),
                                                             uniform(hash_key(k, 3), 1.8, 2.0),
                                                             uniform(hash_key(k, 4), 1.45, 2.3));
    Eigen::Vector2d p;
    if (!free_spot(world, at, at, 4.0, 30.0, 0.5 * size.head<2>().norm(), hash_key(k, 5), p)) {
      continue;
    }
    const Material m = container                          ? Material::kContainerBlue
                       : uniform01(hash_key(k, 6)) < 0.45 ? Material::kCarPaintDark
                                                          : Material::kCarPaintLight;
    out.added.push_back(
        box_occluder(world, p, uniform(hash_key(k, 7), -kPi, kPi), size, m, hash_key(k, 8)));
    ++out.new_objects;
  }
  // People standing about.
  const int people = c.people_min + static_cast<int>(uniform01(hash_key(key, 4)) *
                                                     (c.people_max - c.people_min + 1));
  for (int i = 0; i < std::min(people, c.people_max); ++i) {
    const uint64_t k = hash_key(key, 5, static_cast<uint64_t>(i));
    Eigen::Vector2d p;
    if (!free_spot(world, at, at, 3.0, 15.0, 0.3, hash_key(k, 1), p)) continue;
    out.added.push_back(standing_person({p.x(), p.y(), world.ground_height_m(p.x(), p.y())},
                                        hash_key(k, 2), hash_key(k, 3)));
    ++out.people;
  }
  return out;
}

}  // namespace ishot::sim
