#include "localizer/features/shot.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "localizer/features/fast_atan2.hpp"
#include "localizer/features/reference_frame.hpp"

namespace ishot::localizer {
namespace {

constexpr int kVolumes = 32;
constexpr int kAzimuthSectors = 8;
constexpr int kCosineBins = kShotDims / kVolumes;  // 11
constexpr float kPi = std::numbers::pi_v<float>;

// One count's share along one dimension: bin `own` (the bin the value falls in, i.e. the nearest
// centre) keeps `own_weight`, bin `other` (the next centre on the value's side) gets other_weight.
struct Split {
  int own;
  int other;
  float own_weight;
  float other_weight;
};

// `position` is in units of bin spacing with centres at 0, 1, ..., bins - 1 (Tombari et al. 2010,
// Sec. 5: d is measured in units of the bin spacing). Beyond the first or last centre there is no
// neighbour: the paper's quadrilinear weights keep the whole count (clamp); PCL keeps 1 - d and
// loses the rest (its interpolateSingleChannel).
Split split_linear(float position, int bins, ShotInterpolation mode) noexcept {
  const float last = static_cast<float>(bins - 1);
  if (position <= 0.0f || position >= last) {
    const bool low = position <= 0.0f;
    const float overshoot = low ? -position : position - last;
    const float weight = mode == ShotInterpolation::kPclAdditive ? 1.0f - overshoot : 1.0f;
    const int edge = low ? 0 : bins - 1;
    return {edge, edge, weight, 0.0f};
  }
  const int lower = std::min(static_cast<int>(position), bins - 2);
  const float t = position - static_cast<float>(lower);
  if (t < 0.5f) return {lower, lower + 1, 1.0f - t, t};
  return {lower + 1, lower, t, 1.0f - t};
}

// Azimuth wraps around: sector centres at -pi + (a + 0.5) pi/4, neighbours modulo 8.
Split split_azimuth(float azimuth_rad) noexcept {
  const float position = (azimuth_rad + kPi) / (kPi / 4.0f) - 0.5f;  // in [-0.5, 7.5]
  const float lower_f = std::floor(position);
  const float t = position - lower_f;
  const int lower = (static_cast<int>(lower_f) + kAzimuthSectors) % kAzimuthSectors;
  const int upper = (lower + 1) % kAzimuthSectors;
  if (t < 0.5f) return {lower, upper, 1.0f - t, t};
  return {upper, lower, t, 1.0f - t};
}

struct Histograms {
  std::span<float> shape;      // kVolumes x kCosineBins
  std::span<float> intensity;  // kVolumes x intensity_bins, empty for plain SHOT
  int intensity_bins = 0;
};

// Adds one support point. `spatial` = azimuth, radial, elevation splits; `cosine` and `intensity`
// the splits inside a volume's histograms (`intensity` used when hist.intensity is not empty).
void vote(const Split (&spatial)[3], const Split& cosine, const Split& intensity,
          ShotInterpolation mode, Histograms& hist) noexcept {
  const bool with_intensity = !hist.intensity.empty();
  const int nb = hist.intensity_bins;
  if (mode == ShotInterpolation::kQuadrilinear) {
    for (int a = 0; a < 2; ++a) {
      const int sector = a == 0 ? spatial[0].own : spatial[0].other;
      const float wa = a == 0 ? spatial[0].own_weight : spatial[0].other_weight;
      if (wa == 0.0f) continue;
      for (int r = 0; r < 2; ++r) {
        const int shell = r == 0 ? spatial[1].own : spatial[1].other;
        const float wr = wa * (r == 0 ? spatial[1].own_weight : spatial[1].other_weight);
        if (wr == 0.0f) continue;
        for (int e = 0; e < 2; ++e) {
          const int cone = e == 0 ? spatial[2].own : spatial[2].other;
          const float w = wr * (e == 0 ? spatial[2].own_weight : spatial[2].other_weight);
          if (w == 0.0f) continue;
          const int volume = 4 * sector + 2 * shell + cone;
          float* shape = hist.shape.data() + volume * kCosineBins;
          shape[cosine.own] += w * cosine.own_weight;
          shape[cosine.other] += w * cosine.other_weight;
          if (with_intensity) {
            float* inten = hist.intensity.data() + volume * nb;
            inten[intensity.own] += w * intensity.own_weight;
            inten[intensity.other] += w * intensity.other_weight;
          }
        }
      }
    }
    return;
  }
  // PCL: the count goes to its own volume and bin with the sum of the four own weights, and each
  // dimension's neighbour (the other coordinates kept) gets that dimension's other weight.
  const int own_volume = 4 * spatial[0].own + 2 * spatial[1].own + spatial[2].own;
  const float spatial_own = spatial[0].own_weight + spatial[1].own_weight + spatial[2].own_weight;
  const int neighbour_volume[3] = {4 * spatial[0].other + 2 * spatial[1].own + spatial[2].own,
                                   4 * spatial[0].own + 2 * spatial[1].other + spatial[2].own,
                                   4 * spatial[0].own + 2 * spatial[1].own + spatial[2].other};
  float* shape = hist.shape.data();
  shape[own_volume * kCosineBins + cosine.own] += spatial_own + cosine.own_weight;
  shape[own_volume * kCosineBins + cosine.other] += cosine.other_weight;
  for (int dim = 0; dim < 3; ++dim) {
    shape[neighbour_volume[dim] * kCosineBins + cosine.own] += spatial[dim].other_weight;
  }
  if (with_intensity) {
    float* inten = hist.intensity.data();
    inten[own_volume * nb + intensity.own] += spatial_own + intensity.own_weight;
    inten[own_volume * nb + intensity.other] += intensity.other_weight;
    for (int dim = 0; dim < 3; ++dim) {
      inten[neighbour_volume[dim] * nb + intensity.own] += spatial[dim].other_weight;
    }
  }
}

// Scales `values` to unit L2 norm times `factor`; false when they are all zero.
bool normalize(std::span<float> values, float factor) noexcept {
  double sum2 = 0.0;
  for (const float v : values) sum2 += static_cast<double>(v) * v;
  if (!(sum2 > 0.0)) return false;
  const auto inverse = static_cast<float>(1.0 / std::sqrt(sum2));
  for (float& v : values) v *= inverse;
  if (factor != 1.0f) {
    for (float& v : values) v *= factor;
  }
  return true;
}

struct Job {
  const Cloud& cloud;
  const Normals& normals;
  const NeighborSearch& search;
  const Keypoints& keypoints;
  ReferenceFrameConfig frame;
  ShotInterpolation interpolation;
  // Intensity half: bins == 0 for plain SHOT.
  int intensity_bins = 0;
  float inverse_intensity_scale = 1.0f;
  float shape_factor = 1.0f;
  float intensity_factor = 0.0f;
};

// One keypoint into `row` (zeroed by the caller). noexcept and allocation-free: `support` has
// capacity cloud.size(), so the radius search never grows it.
FeatureStatus describe(const Job& job, uint32_t keypoint, std::vector<Neighbor>& support,
                       std::span<float> row) noexcept {
  const Cloud& cloud = job.cloud;
  const Eigen::Vector3f origin = cloud.point(keypoint);
  const float radius = job.frame.radius_m;
  // The radius query cannot throw here: reserve() made room for every point of the cloud.
  job.search.radius(origin, radius, support);
  ReferenceFrame frame;
  const FeatureStatus status = compute_reference_frame(cloud, origin, support, job.frame, frame);
  if (status != FeatureStatus::kOk) return status;

  Histograms hist{row.first(kShotDims), row.subspan(kShotDims), job.intensity_bins};
  const Eigen::Vector3f z_axis = frame.axes.row(2).transpose();
  const float keypoint_intensity = job.intensity_bins > 0 ? cloud.intensity[keypoint] : 0.0f;
  const Split no_intensity{0, 0, 0.0f, 0.0f};
  const float half_radius = 0.5f * radius;
  int contributing = 0;
  for (const Neighbor& n : support) {
    if (n.dist2_m2 <= 0.0f || job.normals.valid[n.index] == 0) continue;  // keypoint / no normal
    const Eigen::Vector3f local = frame.axes * (cloud.point(n.index) - origin);
    const float distance = std::sqrt(n.dist2_m2);
    const float cosine = std::clamp(job.normals.normal(n.index).dot(z_axis), -1.0f, 1.0f);
    // Elevation angle above the frame's xy plane; volume centres at +-45 deg (PCL: inclination
    // from z, centres at 45 and 135 deg, the same thing).
    // The xy length in double, rounded once: what glibc's hypotf computes for finite input (same
    // bits, checked on 8e7 pairs), without the library call (5 % of the time).
    const auto xy_length = static_cast<float>(std::sqrt(
        static_cast<double>(local.x()) * local.x() + static_cast<double>(local.y()) * local.y()));
    const float elevation = detail::precise_atan2(local.z(), xy_length);
    const Split spatial[3] = {
        split_azimuth(detail::precise_atan2(local.y(), local.x())),
        split_linear(distance / half_radius - 0.5f, 2, job.interpolation),  // centres R/4, 3R/4
        split_linear(elevation / (kPi / 2.0f) + 0.5f, 2, job.interpolation),
    };
    const Split cosine_split = split_linear((1.0f + cosine) * 0.5f * (kCosineBins - 1), kCosineBins,
                                            ShotInterpolation::kQuadrilinear);
    Split intensity_split = no_intensity;
    if (job.intensity_bins > 0) {
      // Paper eq. 3: f = I_P - I_Q, here scaled so that intensity_scale maps to 1.
      const float f =
          std::clamp((keypoint_intensity - cloud.intensity[n.index]) * job.inverse_intensity_scale,
                     -1.0f, 1.0f);
      intensity_split = split_linear((1.0f + f) * 0.5f * static_cast<float>(job.intensity_bins - 1),
                                     job.intensity_bins, ShotInterpolation::kQuadrilinear);
    }
    vote(spatial, cosine_split, intensity_split, job.interpolation, hist);
    ++contributing;
  }
  if (contributing == 0 || !normalize(hist.shape, job.shape_factor)) {
    std::fill(row.begin(), row.end(), 0.0f);
    return FeatureStatus::kNoNormal;
  }
  if (job.intensity_bins > 0) normalize(hist.intensity, job.intensity_factor);
  return FeatureStatus::kOk;
}

void check_inputs(const Cloud& cloud, const Normals& normals, const NeighborSearch& search,
                  const Keypoints& keypoints, const ShotConfig& config, const char* who) {
  const std::string prefix = std::string(who) + ": ";
  if (!(config.radius_m > 0.0f) || !std::isfinite(config.radius_m)) {
    throw std::invalid_argument(prefix + "radius_m must be a positive number of metres");
  }
  if (!(config.min_eigen_gap >= 0.0f && config.min_eigen_gap < 1.0f)) {
    throw std::invalid_argument(prefix + "min_eigen_gap must be in [0, 1)");
  }
  if (normals.size() != cloud.size() || normals.valid.size() != cloud.size()) {
    throw std::invalid_argument(prefix + "normals must be parallel to the cloud (" +
                                std::to_string(normals.size()) + " normals for " +
                                std::to_string(cloud.size()) + " points)");
  }
  check_keypoint_inputs(who, cloud, search, keypoints);
}

void run(const Job& job, int dims, platform::WorkerPool& pool, DescriptorBlock& out) {
  out.resize(job.keypoints.size(), dims);
  std::vector<std::vector<Neighbor>> scratch(static_cast<std::size_t>(pool.size()));
  for (auto& s : scratch) s.reserve(job.cloud.size());
  constexpr std::size_t kChunk = 4;
  pool.parallel_for(job.keypoints.size(), kChunk,
                    [&](std::size_t begin, std::size_t end, int worker) {
                      auto& support = scratch[static_cast<std::size_t>(worker)];
                      for (std::size_t i = begin; i < end; ++i) {
                        out.status(i) = describe(job, job.keypoints[i], support, out.row(i));
                      }
                    });
}

ReferenceFrameConfig frame_config(const ShotConfig& config) noexcept {
  return {config.radius_m, config.min_neighbors, config.min_eigen_gap};
}

}  // namespace

void compute_shot(const Cloud& cloud, const Normals& normals, const NeighborSearch& search,
                  const Keypoints& keypoints, const ShotConfig& config, platform::WorkerPool& pool,
                  DescriptorBlock& out) {
  check_inputs(cloud, normals, search, keypoints, config, "compute_shot");
  const Job job{cloud, normals, search, keypoints, frame_config(config), config.interpolation};
  run(job, kShotDims, pool, out);
}

void compute_ishot(const Cloud& cloud, const Normals& normals, const NeighborSearch& search,
                   const Keypoints& keypoints, const IshotConfig& config,
                   platform::WorkerPool& pool, DescriptorBlock& out) {
  check_inputs(cloud, normals, search, keypoints, config.shot, "compute_ishot");
  if (config.intensity_bins < 2) {
    throw std::invalid_argument("compute_ishot: intensity_bins must be at least 2");
  }
  if (!(config.intensity_scale > 0.0f) || !std::isfinite(config.intensity_scale)) {
    throw std::invalid_argument(
        "compute_ishot: intensity_scale must be positive (100 for raw VLP-16 bytes, 1 for "
        "calibrated [0, 1] intensity)");
  }
  if (!(config.intensity_weight >= 0.0f && config.intensity_weight <= 1.0f)) {
    throw std::invalid_argument("compute_ishot: intensity_weight must be in [0, 1]");
  }
  if (cloud.intensity.size() != cloud.size()) {
    throw std::invalid_argument("compute_ishot: the cloud has no intensity for every point");
  }
  const float w = config.intensity_weight;
  Job job{cloud, normals, search, keypoints, frame_config(config.shot), config.shot.interpolation};
  job.intensity_bins = config.intensity_bins;
  job.inverse_intensity_scale = 1.0f / config.intensity_scale;
  job.shape_factor = std::sqrt(std::max(1.0f - w * w, 0.0f));
  job.intensity_factor = w;
  run(job, ishot_dims(config), pool, out);
}

}  // namespace ishot::localizer
