#pragma once
// The cloud the features work on: structure of arrays, metres, in whatever frame the caller uses
// (base frame for a scan, world frame for a map place). `intensity` is the caller's scale: raw
// sensor bytes (0..255) for ISHOT, calibrated [0, 1] for ISHOT-C; descriptors that use it state
// the range they expect in their config. Not thread-safe for writing; concurrent reads are fine.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace ishot::localizer {

// The range around the sensor within which points are described (paper Sec. IV-B: 40 m): places,
// scans, the coverage measure and the verification's free-space test all cut there.
inline constexpr float kDescriptionRangeM = 40.0f;

struct Cloud {
  std::vector<float> x, y, z;    // m
  std::vector<float> intensity;  // caller's scale (see above)

  [[nodiscard]] std::size_t size() const noexcept { return x.size(); }
  [[nodiscard]] bool empty() const noexcept { return x.empty(); }
  void clear() noexcept {
    x.clear();
    y.clear();
    z.clear();
    intensity.clear();
  }
  void reserve(std::size_t n) {
    x.reserve(n);
    y.reserve(n);
    z.reserve(n);
    intensity.reserve(n);
  }
  void resize(std::size_t n) {
    x.resize(n);
    y.resize(n);
    z.resize(n);
    intensity.resize(n);
  }
  // Allocates only beyond the reserved capacity.
  void push_back(float px, float py, float pz, float pi) {
    x.push_back(px);
    y.push_back(py);
    z.push_back(pz);
    intensity.push_back(pi);
  }
  [[nodiscard]] Eigen::Vector3f point(std::size_t i) const noexcept { return {x[i], y[i], z[i]}; }
};

// Unit surface normals parallel to a Cloud. `valid[i]` is 0 where the neighbourhood was too small
// or degenerate; nx/ny/nz are then 0 (never NaN). `curvature` = lambda_min / (sum of eigenvalues).
struct Normals {
  std::vector<float> nx, ny, nz;
  std::vector<float> curvature;
  std::vector<uint8_t> valid;

  [[nodiscard]] std::size_t size() const noexcept { return nx.size(); }
  void resize(std::size_t n) {
    nx.resize(n);
    ny.resize(n);
    nz.resize(n);
    curvature.resize(n);
    valid.resize(n);
  }
  [[nodiscard]] Eigen::Vector3f normal(std::size_t i) const noexcept {
    return {nx[i], ny[i], nz[i]};
  }
};

// Keypoints are indices into the cloud they were detected on.
using Keypoints = std::vector<uint32_t>;

}  // namespace ishot::localizer
