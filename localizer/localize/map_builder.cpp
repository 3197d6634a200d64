#include "localizer/localize/map_builder.hpp"

#include <array>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "platform/clock.hpp"

namespace ishot::localizer {

namespace {

// Every feature parameter that changes a keypoint or a descriptor: stored so that queries use
// the map's.
template <class Fn>
void for_each_parameter(FeatureConfig& c, Fn&& fn) {
  fn("features.voxel.leaf_size_m", c.voxel.leaf_size_m);
  fn("features.normals.radius_m", c.normals.radius_m);
  fn("features.normals.min_neighbors", c.normals.min_neighbors);
  fn("features.iss.salient_radius_m", c.iss.salient_radius_m);
  fn("features.iss.non_max_radius_m", c.iss.non_max_radius_m);
  fn("features.iss.gamma_21", c.iss.gamma_21);
  fn("features.iss.gamma_32", c.iss.gamma_32);
  fn("features.iss.min_neighbors", c.iss.min_neighbors);
  fn("features.iss.border_radius_m", c.iss.border_radius_m);
  fn("features.iss.border_angle_rad", c.iss.border_angle_rad);
  fn("features.iss.min_l3_over_l1", c.iss.min_l3_over_l1);
  fn("features.iss.density_radius_m", c.iss.density_radius_m);
  fn("features.shot.radius_m", c.shot.radius_m);
  fn("features.shot.min_neighbors", c.shot.min_neighbors);
  fn("features.shot.min_eigen_gap", c.shot.min_eigen_gap);
  fn("features.ishot.shot.radius_m", c.ishot.shot.radius_m);
  fn("features.ishot.shot.min_neighbors", c.ishot.shot.min_neighbors);
  fn("features.ishot.shot.min_eigen_gap", c.ishot.shot.min_eigen_gap);
  fn("features.ishot.intensity_bins", c.ishot.intensity_bins);
  fn("features.ishot.intensity_scale", c.ishot.intensity_scale);
  fn("features.ishot.intensity_weight", c.ishot.intensity_weight);
  fn("features.calibrated_intensity_scale", c.calibrated_intensity_scale);
}

std::string format_value(float v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", static_cast<double>(v));
  return text;
}
std::string format_value(int v) { return std::to_string(v); }

bool parse_value(std::string_view text, float& out) {
  // strtof on a bounded copy: from_chars for float is not in every libstdc++ we build with.
  const std::string copy(text);
  char* end = nullptr;
  const float v = std::strtof(copy.c_str(), &end);
  if (end == copy.c_str() || *end != '\0') return false;
  out = v;
  return true;
}
bool parse_value(std::string_view text, int& out) {
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && ptr == text.data() + text.size();
}

constexpr std::string_view kChannelKey = "voting.intensity";

}  // namespace

const char* voting_section(IntensityChannel intensity) noexcept {
  return intensity == IntensityChannel::kCalibrated ? "ishot-c" : "ishot";
}

MapBuilder::MapBuilder(const MapBuildConfig& config) : config_(config) {
  if (!(config_.features.voxel.leaf_size_m > 0.0f)) {
    throw std::invalid_argument("MapBuilder: features.voxel.leaf_size_m must be > 0");
  }
  db_.add_descriptor_section(voting_section(config_.intensity),
                             descriptor_dims(DescriptorKind::kIshot, config_.features));
  db_.add_descriptor_section(kVerifySection,
                             descriptor_dims(DescriptorKind::kShot, config_.features));
  db_.metadata.emplace_back("format", "ishot-map");
  db_.metadata.emplace_back(
      std::string(kChannelKey),
      config_.intensity == IntensityChannel::kCalibrated ? "calibrated" : "raw");
  FeatureConfig copy = config_.features;
  for_each_parameter(copy, [&](const char* key, auto& value) {
    db_.metadata.emplace_back(key, format_value(value));
  });
}

void MapBuilder::add_metadata(const std::string& key, const std::string& value) {
  for (const auto& [k, v] : db_.metadata) {
    if (k == key) throw std::invalid_argument("MapBuilder: metadata key " + key + " already set");
  }
  db_.metadata.emplace_back(key, value);
}

void MapBuilder::add_place(const Place& place, const Eigen::Vector3f& viewpoint_world,
                           platform::WorkerPool& pool) {
  const bool calibrated = config_.intensity == IntensityChannel::kCalibrated;
  if (calibrated && place.intensity_calibrated.size() != place.cloud.size()) {
    throw std::invalid_argument(
        "MapBuilder: ishot-c needs calibrated intensity for every place point (place " +
        std::to_string(place.id) + " has " + std::to_string(place.intensity_calibrated.size()) +
        " for " + std::to_string(place.cloud.size()) + " points); give an intensity LUT");
  }
  ++stats_.places;
  const std::array<const DescriptorBlock*, 2> blocks{&ishot_, &shot_};
  if (place.cloud.empty()) {
    ++stats_.empty_places;
    const Cloud none;
    const Normals no_normals;
    ishot_.resize(0, descriptor_dims(DescriptorKind::kIshot, config_.features));
    shot_.resize(0, kShotDims);
    db_.add_place(place.id, place.center_t_ns, place.T_world_base, none, no_normals, Keypoints{},
                  blocks);
    return;
  }
  const int64_t t0 = platform::monotonic_ns();
  prepare_cloud(
      place.cloud,
      calibrated ? std::span<const float>(place.intensity_calibrated) : std::span<const float>(),
      viewpoint_world, config_.features, pool, prepared_);
  const int64_t t1 = platform::monotonic_ns();
  describe(prepared_, DescriptorKind::kIshot, config_.intensity, config_.features, pool, ishot_);
  describe(prepared_, DescriptorKind::kShot, IntensityChannel::kRaw, config_.features, pool, shot_);
  const int64_t t2 = platform::monotonic_ns();
  db_.add_place(place.id, place.center_t_ns, place.T_world_base, prepared_.voxels,
                prepared_.normals, prepared_.keypoints, blocks);
  stats_.voxels += prepared_.voxels.size();
  stats_.keypoints += prepared_.keypoints.size();
  stats_.ishot_ok += ishot_.count_ok();
  stats_.shot_ok += shot_.count_ok();
  stats_.prepare_s += static_cast<double>(t1 - t0) * 1e-9;
  stats_.describe_s += static_cast<double>(t2 - t1) * 1e-9;
}

DbFeatures feature_config_from_db(const PlaceDbView& db, const FeatureConfig& base) {
  DbFeatures out;
  out.features = base;
  const auto find = [&](std::string_view key) -> const std::string* {
    for (const auto& [k, v] : db.metadata) {
      if (k == key) return &v;
    }
    return nullptr;
  };
  for_each_parameter(out.features, [&](const char* key, auto& value) {
    if (const std::string* text = find(key)) {
      if (!parse_value(*text, value)) {
        throw PlaceDbError(
            "place database metadata: " + std::string(key) + "=" + *text + " is not a number",
            "metadata");
      }
    }
  });
  const std::string* channel = find(kChannelKey);
  if (channel != nullptr && *channel == "calibrated") {
    out.intensity = IntensityChannel::kCalibrated;
  } else if (channel == nullptr || *channel == "raw") {
    out.intensity = IntensityChannel::kRaw;
  } else {
    throw PlaceDbError(
        "place database metadata: voting.intensity=" + *channel + " (expected raw or calibrated)",
        "metadata");
  }
  const char* section = voting_section(out.intensity);
  if (db.find_descriptors(section) == nullptr || db.find_descriptors(kVerifySection) == nullptr) {
    throw PlaceDbError(std::string("place database has no \"") + section + "\" and \"" +
                           kVerifySection +
                           "\" descriptor sections (not built by ishot build-map?)",
                       "section table");
  }
  return out;
}

}  // namespace ishot::localizer
