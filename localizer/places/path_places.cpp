#include "localizer/places/path_places.hpp"

#include <cmath>
#include <stdexcept>

namespace ishot::localizer {

std::vector<PathPlace> plan_path_places(std::span<const Eigen::Vector3d> positions,
                                        const PathPlaceConfig& config) {
  if (!(config.spacing_m > 0.0f) || !std::isfinite(config.spacing_m)) {
    throw std::invalid_argument("PathPlaceConfig.spacing_m must be finite and > 0");
  }
  if (!(config.window_m >= 0.0f) || !std::isfinite(config.window_m)) {
    throw std::invalid_argument("PathPlaceConfig.window_m must be finite and >= 0");
  }
  std::vector<PathPlace> out;
  if (config.window_m == 0.0f) {
    for (std::size_t i = 0; i < positions.size(); ++i) out.push_back({i, {i}});
    return out;
  }
  std::vector<double> s(positions.size(), 0.0);  // path position of each cloud
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!positions[i].allFinite()) {
      throw std::invalid_argument("plan_path_places: position " + std::to_string(i) +
                                  " is not finite");
    }
    if (i > 0) s[i] = s[i - 1] + (positions[i] - positions[i - 1]).norm();
  }
  if (positions.empty()) return out;
  std::size_t nearest = 0;
  for (double target = 0.0; target <= s.back() + 0.5 * config.spacing_m;
       target += config.spacing_m) {
    while (nearest + 1 < s.size() &&
           std::abs(s[nearest + 1] - target) <= std::abs(s[nearest] - target)) {
      ++nearest;
    }
    if (!out.empty() && out.back().centre == nearest) continue;  // a long jump between clouds
    PathPlace place{nearest, {}};
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (std::abs(s[i] - s[nearest]) <= config.window_m) place.members.push_back(i);
    }
    out.push_back(std::move(place));
  }
  return out;
}

}  // namespace ishot::localizer
