#pragma once
// Things that stand close to the sensor during a test scan but are not in the map: people,
// crates, a parked van (the paper's occlusion set: "buildings, cars, passengers and industrial
// items"). OccludedScene adds them, opaque, to another scene for that scan only.
#include <vector>

#include "sim/world/scene.hpp"

namespace ishot::sim {

struct Occluder {
  enum class Shape : uint8_t { kVerticalCylinder, kBox };
  Shape shape = Shape::kBox;
  Eigen::Vector3d base_m = Eigen::Vector3d::Zero();  // centre of the footprint on the ground
  double yaw_rad = 0.0;                              // box x axis from east towards north
  Eigen::Vector3d size_m{1.0, 1.0,
                         1.0};  // box: length, width, height; cylinder: diameter, -, height
  float reflectivity = 0.3f;
  uint8_t material = 0;
};

// A person standing at base_m (on the ground): 0.45 m across, 1.6-1.9 m tall, clothing of
// reflectivity 0.15-0.6, the height and the clothing drawn from their keys.
[[nodiscard]] Occluder standing_person(const Eigen::Vector3d& base_m, uint64_t height_key,
                                       uint64_t reflectivity_key) noexcept;

class OccludedScene final : public Scene {
 public:
  OccludedScene(const Scene& base, std::vector<Occluder> occluders);
  std::size_t cast(const Ray& ray, uint64_t ray_key,
                   std::span<SurfaceHit> out) const noexcept override;
  [[nodiscard]] const std::vector<Occluder>& occluders() const noexcept { return occluders_; }

 private:
  const Scene& base_;
  std::vector<Occluder> occluders_;
};

// Nearest intersection of the ray with one occluder: range [m] and outward normal; false if none.
[[nodiscard]] bool intersect(const Occluder& o, const Ray& ray, double& range_m,
                             Eigen::Vector3d& normal) noexcept;

}  // namespace ishot::sim
