#include "sim/scenario/occluders.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "sim/sensor/hash_random.hpp"
#include "sim/world/material.hpp"

namespace ishot::sim {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

Occluder standing_person(const Eigen::Vector3d& base_m, uint64_t height_key,
                         uint64_t reflectivity_key) noexcept {
  Occluder o;
  o.shape = Occluder::Shape::kVerticalCylinder;
  o.base_m = base_m;
  o.size_m = {0.45, 0.45, uniform(height_key, 1.6, 1.9)};
  o.reflectivity = static_cast<float>(uniform(reflectivity_key, 0.15, 0.6));
  o.material = static_cast<uint8_t>(Material::kCount);  // not a world material
  return o;
}

OccludedScene::OccludedScene(const Scene& base, std::vector<Occluder> occluders)
    : base_(base), occluders_(std::move(occluders)) {}

bool intersect(const Occluder& o, const Ray& ray, double& range_m,
               Eigen::Vector3d& normal) noexcept {
  const double c = std::cos(o.yaw_rad), s = std::sin(o.yaw_rad);
  // Ray in the occluder's frame: origin at the footprint centre, x along yaw, z up.
  const Eigen::Vector3d d0 = ray.origin - o.base_m;
  const Eigen::Vector3d p(c * d0.x() + s * d0.y(), -s * d0.x() + c * d0.y(), d0.z());
  const Eigen::Vector3d v(c * ray.direction.x() + s * ray.direction.y(),
                          -s * ray.direction.x() + c * ray.direction.y(), ray.direction.z());
  double best = kInf;
  Eigen::Vector3d n_local = Eigen::Vector3d::Zero();
  if (o.shape == Occluder::Shape::kBox) {
    // Slab test against [-L/2, L/2] x [-W/2, W/2] x [0, H].
    const Eigen::Vector3d lo(-0.5 * o.size_m.x(), -0.5 * o.size_m.y(), 0.0);
    const Eigen::Vector3d hi(0.5 * o.size_m.x(), 0.5 * o.size_m.y(), o.size_m.z());
    double t_near = -kInf, t_far = kInf;
    int axis = -1;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(v[a]) < 1e-12) {
        if (p[a] < lo[a] || p[a] > hi[a]) return false;
        continue;
      }
      double t0 = (lo[a] - p[a]) / v[a], t1 = (hi[a] - p[a]) / v[a];
      if (t0 > t1) std::swap(t0, t1);
      if (t0 > t_near) {
        t_near = t0;
        axis = a;
      }
      t_far = std::min(t_far, t1);
    }
    if (t_near > t_far || t_near <= 0.0 || axis < 0) return false;  // miss, or origin inside
    best = t_near;
    n_local[axis] = v[axis] > 0 ? -1.0 : 1.0;
  } else {
    // Vertical cylinder of radius D/2 from z = 0 to H: side wall, then the top cap.
    const double r = 0.5 * o.size_m.x();
    const double a = v.x() * v.x() + v.y() * v.y();
    if (a > 1e-12) {
      const double b = p.x() * v.x() + p.y() * v.y();
      const double q = p.x() * p.x() + p.y() * p.y() - r * r;
      const double disc = b * b - a * q;
      if (disc >= 0.0 && q > 0.0) {
        const double t = (-b - std::sqrt(disc)) / a;
        const double z = p.z() + t * v.z();
        if (t > 0.0 && z >= 0.0 && z <= o.size_m.z()) {
          best = t;
          n_local = Eigen::Vector3d(p.x() + t * v.x(), p.y() + t * v.y(), 0.0).normalized();
        }
      }
    }
    if (std::abs(v.z()) > 1e-12) {
      const double t = (o.size_m.z() - p.z()) / v.z();
      const double x = p.x() + t * v.x(), y = p.y() + t * v.y();
      if (t > 0.0 && t < best && x * x + y * y <= r * r) {
        best = t;
        n_local = Eigen::Vector3d(0, 0, v.z() > 0 ? -1.0 : 1.0);
      }
    }
  }
  if (!(best < ray.max_range_m)) return false;
  range_m = best;
  normal = Eigen::Vector3d(c * n_local.x() - s * n_local.y(), s * n_local.x() + c * n_local.y(),
                           n_local.z());
  return true;
}

std::size_t OccludedScene::cast(const Ray& ray, uint64_t ray_key,
                                std::span<SurfaceHit> out) const noexcept {
  double nearest = kInf;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  const Occluder* hit = nullptr;
  for (const Occluder& o : occluders_) {
    double r;
    Eigen::Vector3d n;
    if (intersect(o, ray, r, n) && r < nearest) {
      nearest = r;
      normal = n;
      hit = &o;
    }
  }
  const std::size_t n_base = base_.cast(ray, ray_key, out);
  if (hit == nullptr) return n_base;
  // Keep the scene's crossings before the occluder, then the occluder (opaque: the ray stops).
  std::size_t n = 0;
  while (n < n_base && out[n].range_m < nearest) ++n;
  if (n == out.size()) return n;
  SurfaceHit& h = out[n];
  h.range_m = nearest;
  h.normal = normal.cast<float>();
  h.reflectivity = hit->reflectivity;
  h.material = hit->material;
  h.partial = false;
  h.coverage = 1.0f;
  return n + 1;
}

}  // namespace ishot::sim
