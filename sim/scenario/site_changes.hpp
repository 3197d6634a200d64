#pragma once
// The site as a test scan finds it after the mapping drive (the `changed` set): some of the
// movable things the map saw are gone (RemovedScene hides them from another scene: a ray goes
// on through where they stood), some stand elsewhere, new ones are parked, and people stand
// about (Occluder boxes and cylinders, occluders.hpp). draw_site_changes picks them per scan.
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "sim/scenario/occluders.hpp"
#include "sim/world/scene.hpp"
#include "sim/world/world.hpp"

namespace ishot::sim {

// A world object taken away: the space of its footprint box, from a little below its base to a
// little above its top.
struct RemovedBox {
  Eigen::Vector3d base_m = Eigen::Vector3d::Zero();  // footprint centre at the base
  double yaw_rad = 0.0;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // length, width, height
};

class RemovedScene final : public Scene {
 public:
  RemovedScene(const Scene& base, std::vector<RemovedBox> removed);
  // The base scene's crossings, without those inside a removed box: the ray goes on from where
  // it leaves the box.
  std::size_t cast(const Ray& ray, uint64_t ray_key,
                   std::span<SurfaceHit> out) const noexcept override;

 private:
  const Scene& base_;
  std::vector<RemovedBox> removed_;
};

// How much of the site changes around one scan of the set.
struct SiteChangeConfig {
  double view_m = 40.0;  // the movable objects within this of the sensor ...
  double changed_min = 0.10, changed_max = 0.30;  // ... of which this share changes (per scan)
  double moved_share = 0.5;  // of the changed vehicles, the share moved (the rest removed)
  double moved_min_m = 3.0, moved_max_m = 8.0;  // how far a moved vehicle stands from before
  int people_min = 1, people_max = 4;           // people standing 3-15 m from the sensor
};

struct SiteChanges {
  std::vector<RemovedBox> removed;  // vehicles and containers gone (moved ones included)
  std::vector<Occluder> added;      // moved and new vehicles and containers, people
  int moved = 0, new_objects = 0, people = 0;
};

// The changes around a scan at `at` (x, y), drawn from `key`: vehicles and containers on the
// ground (with what is stacked on them) removed or moved, as many new ones parked on free
// ground 4-30 m away, and people; nothing within 2.5 m of the sensor.
[[nodiscard]] SiteChanges draw_site_changes(const World& world, const Eigen::Vector2d& at,
                                            const SiteChangeConfig& config, uint64_t key);

}  // namespace ishot::sim
