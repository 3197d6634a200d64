#pragma once
// ISHOT's intensity scale (IshotConfig::intensity_scale) from a map's own intensities, so that
// one default serves any sensor's units: VLP-16 bytes (0-255), an Ouster's photon counts (1 to
// thousands), KITTI's reflectance (0-1). ISHOT bins the difference to the keypoint's intensity
// over [-scale, +scale]; a scale far above the intensities' spread puts every difference in the
// middle bins, one far below it saturates the edge bins. The scale is a high percentile of the
// map's intensities (docs/localization.md says which one and which data chose it). The
// database stores it (features.ishot.intensity_scale) and every query is described with it.
#include <cstddef>
#include <span>

namespace ishot::localizer {

struct IntensityScaleConfig {
  // Of the finite intensities, in (0, 1]. 0.999 was chosen on the BALM yard's first query half
  // (eval-descriptors, ISHOT vs SHOT AUC: scale 100 -8.8 %, p95 +0.7 %, p99 +3.8 %, p99.9
  // +5.8 %); it gives 100 on a real VLP-16 capture (the paper's 100 for its bytes) and 0.89 on
  // KITTI's reflectance (where 1 was used).
  double percentile = 0.999;
  std::size_t max_samples = std::size_t{1} << 22;  // every k-th value, at most this many
};

// The scale of `intensities` (finite values only; any sign); throws std::invalid_argument on a
// bad config, or when there is no finite value or the percentile is not positive (a scale must
// be > 0: the map's intensities are all zero or negative).
[[nodiscard]] float intensity_scale_from(std::span<const float> intensities,
                                         const IntensityScaleConfig& config = {});

}  // namespace ishot::localizer
