#include "localizer/features/intensity_scale.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace ishot::localizer {

float intensity_scale_from(std::span<const float> intensities, const IntensityScaleConfig& config) {
  if (!(config.percentile > 0.0 && config.percentile <= 1.0) || config.max_samples == 0) {
    throw std::invalid_argument(
        "IntensityScaleConfig: percentile must be in (0, 1] and max_samples > 0");
  }
  const std::size_t stride =
      std::max<std::size_t>(1, (intensities.size() + config.max_samples - 1) / config.max_samples);
  std::vector<float> sample;
  sample.reserve(std::min(intensities.size(), config.max_samples));
  for (std::size_t i = 0; i < intensities.size(); i += stride) {
    if (std::isfinite(intensities[i])) sample.push_back(intensities[i]);
  }
  if (sample.empty()) throw std::invalid_argument("intensity scale: no finite intensity");
  // The value at rank ceil(p n) - 1: p = 1 is the maximum, p = 0.5 of 1..4 is 2.
  const auto rank = static_cast<std::size_t>(
      std::max(0.0, std::ceil(config.percentile * static_cast<double>(sample.size())) - 1.0));
  std::nth_element(sample.begin(), sample.begin() + static_cast<std::ptrdiff_t>(rank),
                   sample.end());
  const float scale = sample[rank];
  if (!(scale > 0.0f)) {
    throw std::invalid_argument(
        "intensity scale: the " + std::to_string(100.0 * config.percentile) +
        " % percentile of the intensities is not positive (" + std::to_string(scale) + ")");
  }
  return scale;
}

}  // namespace ishot::localizer
