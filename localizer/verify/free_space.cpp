#include "localizer/verify/free_space.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace ishot::localizer {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kRadToDeg = 57.29577951308232f;
}  // namespace

FreeSpaceCheck::FreeSpaceCheck(const FreeSpaceConfig& config) : config_(config) {
  const auto fail = [](const char* what) {
    throw std::invalid_argument(std::string("FreeSpaceConfig.") + what);
  };
  if (!(config.bin_deg >= 0.1f && config.bin_deg <= 10.0f)) fail("bin_deg must be in [0.1, 10]");
  if (!(config.margin_m >= 0.0f) || !(config.margin_ratio >= 0.0f)) fail("margins must be >= 0");
  if (!(config.max_range_m > config.min_range_m) || !(config.min_range_m >= 0.0f)) {
    fail("need 0 <= min_range_m < max_range_m");
  }
  if (config.max_map_points < 1) fail("max_map_points must be >= 1");
  azimuth_bins_ = static_cast<int>(std::ceil(360.0f / config.bin_deg));
  elevation_bins_ = static_cast<int>(std::ceil(180.0f / config.bin_deg));
  nearest_.assign(static_cast<std::size_t>(azimuth_bins_) * elevation_bins_, kInf);
  raw_ = nearest_;
}

int FreeSpaceCheck::bin_of(const Eigen::Vector3f& d, float& range) const noexcept {
  range = d.norm();
  if (!(range > 0.0f) || !std::isfinite(range)) return -1;
  const float azimuth = std::atan2(d.y(), d.x()) * kRadToDeg + 180.0f;  // [0, 360]
  const float elevation = std::asin(std::clamp(d.z() / range, -1.0f, 1.0f)) * kRadToDeg + 90.0f;
  const int a = std::min(azimuth_bins_ - 1, static_cast<int>(azimuth / config_.bin_deg));
  const int e = std::min(elevation_bins_ - 1, static_cast<int>(elevation / config_.bin_deg));
  return e * azimuth_bins_ + a;
}

void FreeSpaceCheck::set_scan(const Cloud& scan, const Eigen::Vector3f& viewpoint) {
  viewpoint_ = viewpoint;
  std::fill(raw_.begin(), raw_.end(), kInf);
  for (std::size_t i = 0; i < scan.size(); ++i) {
    float range = 0.0f;
    const int b = bin_of(scan.point(i) - viewpoint, range);
    if (b >= 0)
      raw_[static_cast<std::size_t>(b)] = std::min(raw_[static_cast<std::size_t>(b)], range);
  }
  // The nearest return of the bin and its 8 neighbours (azimuth wraps): a map point at a bin's
  // edge is compared with what the scan saw on either side, and sparse beams leave fewer holes.
  for (int e = 0; e < elevation_bins_; ++e) {
    for (int a = 0; a < azimuth_bins_; ++a) {
      float m = kInf;
      for (int de = -1; de <= 1; ++de) {
        const int ee = e + de;
        if (ee < 0 || ee >= elevation_bins_) continue;
        for (int da = -1; da <= 1; ++da) {
          const int aa = (a + da + azimuth_bins_) % azimuth_bins_;
          m = std::min(m, raw_[static_cast<std::size_t>(ee * azimuth_bins_ + aa)]);
        }
      }
      nearest_[static_cast<std::size_t>(e * azimuth_bins_ + a)] = m;
    }
  }
}

FreeSpaceResult FreeSpaceCheck::test(const Cloud& map,
                                     const Eigen::Isometry3d& T_world_base) const {
  FreeSpaceResult out;
  const Eigen::Isometry3f T_base_world = T_world_base.inverse().cast<float>();
  const std::size_t stride =
      std::max<std::size_t>(1, (map.size() + static_cast<std::size_t>(config_.max_map_points) - 1) /
                                   static_cast<std::size_t>(config_.max_map_points));
  for (std::size_t i = 0; i < map.size(); i += stride) {
    float range = 0.0f;
    const int b = bin_of(T_base_world * map.point(i) - viewpoint_, range);
    if (b < 0 || range < config_.min_range_m || range > config_.max_range_m) continue;
    const float seen = nearest_[static_cast<std::size_t>(b)];
    if (!std::isfinite(seen)) continue;  // no return around this direction: nothing known
    ++out.tested;
    if (range < seen - config_.margin_m - config_.margin_ratio * range) ++out.violations;
  }
  return out;
}

}  // namespace ishot::localizer
