// The site as the changed set's scans find it: a removed object lets rays through to what lies
// behind and below it and leaves every other ray as the world answers it; the changes drawn
// around a scan keep clear of the sensor and follow their key.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "sim/scenario/scenario.hpp"
#include "sim/scenario/site_changes.hpp"

namespace ishot::sim {
namespace {

const World& small_world() {
  static const World world(scenario_preset(ScenarioSize::kSmall, 9).world, 9);
  return world;
}

const WorldObject& first_vehicle(const World& world) {
  for (const WorldObject& o : world.objects()) {
    if (o.type == ObjectType::kVehicle) return o;
  }
  throw std::runtime_error("no vehicle in the world");
}

// A ray from 12 m beside the vehicle, level at half its height, towards its centre.
Ray towards(const WorldObject& v, double bearing_rad) {
  Ray ray;
  const Eigen::Vector3d centre = v.position_m + Eigen::Vector3d(0, 0, 0.5 * v.size_m.z());
  ray.origin = centre + 12.0 * Eigen::Vector3d(std::cos(bearing_rad), std::sin(bearing_rad), 0.0);
  ray.direction = (centre - ray.origin).normalized();
  return ray;
}

TEST(RemovedScene, ARemovedVehicleLetsRaysThroughAndLeavesTheRestAsItWas) {
  const World& world = small_world();
  const WorldObject& v = first_vehicle(world);
  const RemovedScene without(world, {{v.position_m, v.yaw_rad, v.size_m}});
  std::array<SurfaceHit, 8> a{}, b{};
  int through = 0;
  for (int k = 0; k < 8; ++k) {
    const Ray ray = towards(v, k * 0.785);
    const std::size_t n = world.cast(ray, 7, a);
    ASSERT_GE(n, 1u);
    // The world stops the ray at the vehicle (within its half diagonal of the centre) ...
    const double half_diagonal = 0.5 * v.size_m.head<2>().norm();
    if (a[n - 1].range_m > 12.0 - half_diagonal - 0.05 && a[n - 1].range_m < 12.0) {
      // ... the scene without it does not: the ray goes on beyond the vehicle, or nowhere.
      const std::size_t m = without.cast(ray, 7, b);
      EXPECT_TRUE(m == 0 || b[m - 1].range_m > 12.0 + 0.5 * v.size_m.y()) << k;
      ++through;
    }
  }
  EXPECT_GE(through, 4);  // 5 of 8: a neighbour stands in the way of the others
  // Straight down onto where it stood: the ground, at the ground's height.
  Ray down;
  down.origin = v.position_m + Eigen::Vector3d(0, 0, 10.0);
  down.direction = -Eigen::Vector3d::UnitZ();
  const std::size_t m = without.cast(down, 7, b);
  ASSERT_GE(m, 1u);
  const double ground = world.ground_height_m(v.position_m.x(), v.position_m.y());
  EXPECT_NEAR(down.origin.z() - b[m - 1].range_m, ground, 0.05);
  EXPECT_LE(b[m - 1].material, static_cast<uint8_t>(Material::kRoadPaintWhite));
  // A ray that does not come near it: the world's answer, hit for hit.
  Ray away = towards(v, 0.0);
  away.origin += Eigen::Vector3d(0, 0, 30.0);
  away.direction = Eigen::Vector3d(1, 0.2, -0.4).normalized();
  const std::size_t n = world.cast(away, 3, a);
  ASSERT_EQ(without.cast(away, 3, b), n);
  for (std::size_t i = 0; i < n; ++i) EXPECT_DOUBLE_EQ(a[i].range_m, b[i].range_m);
}

TEST(SiteChanges, EveryMovableThingInViewChangesAndNothingStandsOnTheSensor) {
  const World& world = small_world();
  const WorldObject& v = first_vehicle(world);
  const Eigen::Vector2d at = v.position_m.head<2>() + Eigen::Vector2d(8.0, 0.0);
  SiteChangeConfig all;
  all.changed_min = all.changed_max = 1.0;
  const SiteChanges changes = draw_site_changes(world, at, all, 42);
  int in_view = 0;
  for (const WorldObject& o : world.objects()) {
    const bool ground_container =
        o.type == ObjectType::kContainer &&
        o.position_m.z() <= world.ground_height_m(o.position_m.x(), o.position_m.y()) + 0.05;
    if ((o.type == ObjectType::kVehicle || ground_container) &&
        (o.position_m.head<2>() - at).norm() <= all.view_m) {
      ++in_view;
    }
  }
  ASSERT_GE(in_view, 1);
  EXPECT_GE(static_cast<int>(changes.removed.size()), in_view);  // stacked ones go as well
  EXPECT_GE(changes.people, all.people_min);
  EXPECT_LE(changes.people, all.people_max);
  EXPECT_EQ(static_cast<int>(changes.added.size()),
            changes.moved + changes.new_objects + changes.people);
  for (const Occluder& o : changes.added) {
    EXPECT_GE((o.base_m.head<2>() - at).norm(), 2.5) << o.base_m.transpose();
  }
  // The same key, the same changes; another, others.
  const SiteChanges again = draw_site_changes(world, at, all, 42);
  ASSERT_EQ(again.added.size(), changes.added.size());
  for (std::size_t i = 0; i < again.added.size(); ++i) {
    EXPECT_EQ(again.added[i].base_m, changes.added[i].base_m);
  }
  const SiteChanges other = draw_site_changes(world, at, all, 43);
  EXPECT_NE(other.added.front().base_m, changes.added.front().base_m);
  // None changes with a share of 0; people still stand about.
  SiteChangeConfig none = all;
  none.changed_min = none.changed_max = 0.0;
  const SiteChanges still = draw_site_changes(world, at, none, 42);
  EXPECT_TRUE(still.removed.empty());
  EXPECT_EQ(still.moved, 0);
}

}  // namespace
}  // namespace ishot::sim
