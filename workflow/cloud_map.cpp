#include "workflow/cloud_map.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "localizer/features/intensity_scale.hpp"
#include "localizer/localize/fit_level.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::workflow {

namespace {

void check_sequence(const CloudSequence& clouds) {
  if (clouds.size() == 0) throw InputError("no clouds to build a map from");
  if (clouds.frame.size() != clouds.size() || clouds.t_s.size() != clouds.size() || !clouds.read) {
    throw InputError("a cloud sequence needs a frame, a time and a pose per cloud, and a reader");
  }
  for (std::size_t i = 0; i < clouds.size(); ++i) {
    if (!clouds.T_world_sensor[i].matrix().allFinite()) {
      throw InputError("the pose of cloud " + std::to_string(i) + " is not finite");
    }
  }
}

}  // namespace

localizer::Place read_path_place(const CloudSequence& clouds, const localizer::PathPlace& plan,
                                 float cut_range_m) {
  localizer::Place place;
  place.center_t_ns = static_cast<int64_t>(std::llround(clouds.t_s.at(plan.centre) * 1e9));
  place.T_world_base = clouds.T_world_sensor.at(plan.centre);
  const float cut2 = cut_range_m * cut_range_m;
  for (std::size_t member : plan.members) {
    const localizer::Cloud sensor = clouds.read(member);
    const Eigen::Isometry3f T = clouds.T_world_sensor.at(member).cast<float>();
    place.cloud.reserve(place.cloud.size() + sensor.size());
    for (std::size_t k = 0; k < sensor.size(); ++k) {
      const Eigen::Vector3f p_sensor = sensor.point(k);
      if (cut_range_m > 0.0f && !(p_sensor.squaredNorm() <= cut2)) continue;
      const Eigen::Vector3f p = T * p_sensor;
      place.cloud.push_back(p.x(), p.y(), p.z(), sensor.intensity[k]);
    }
  }
  return place;
}

float cloud_intensity_scale(const CloudSequence& clouds, std::size_t max_clouds) {
  if (clouds.size() == 0 || max_clouds == 0) throw InputError("no clouds for the intensity scale");
  const std::size_t stride = (clouds.size() + max_clouds - 1) / max_clouds;
  std::vector<float> intensities;
  for (std::size_t i = 0; i < clouds.size(); i += stride) {
    const localizer::Cloud cloud = clouds.read(i);
    intensities.insert(intensities.end(), cloud.intensity.begin(), cloud.intensity.end());
  }
  try {
    return localizer::intensity_scale_from(intensities);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("the map's clouds: ") + e.what() + "; give the intensity scale");
  }
}

std::optional<double> store_fit_level(localizer::MapBuilder& builder, platform::WorkerPool& pool) {
  const std::optional<double> level =
      localizer::map_fit_residual_m2(builder.db().view(), localizer::FitLevelConfig{}, pool);
  if (!level) return std::nullopt;
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", *level);
  builder.add_metadata(localizer::kFitResidualKey, text);
  return std::strtod(text, nullptr);  // what the map stores
}

CloudMap build_cloud_map(const CloudSequence& clouds, const CloudMapConfig& config,
                         platform::WorkerPool& pool,
                         const std::function<void(std::size_t, std::size_t)>& progress) {
  check_sequence(clouds);
  if (!(config.range_m >= 0.0f) || !(config.intensity_scale >= 0.0f)) {
    throw InputError("the range cut and the intensity scale must be >= 0");
  }
  std::vector<Eigen::Vector3d> positions;
  for (const Eigen::Isometry3d& T : clouds.T_world_sensor) positions.push_back(T.translation());
  std::vector<localizer::PathPlace> plan;
  try {
    plan = localizer::plan_path_places(positions, config.path);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("place plan: ") + e.what());
  }
  localizer::MapBuildConfig build;
  build.intensity = localizer::IntensityChannel::kRaw;  // clouds carry no per-beam LUT
  // Any sensor's units: the map's own scale unless given (stored; queries use it).
  build.features.ishot.intensity_scale =
      config.intensity_scale > 0.0f ? config.intensity_scale : cloud_intensity_scale(clouds);
  // One cloud per place: the cut around its sensor is the place's own (prepare_cloud). Merged
  // clouds are cut around each one's own sensor here, as a recording's points are.
  const bool merged = config.path.window_m > 0.0f;
  build.features.max_range_m = merged ? 0.0f : config.range_m;
  localizer::MapBuilder builder(build);
  builder.add_metadata("source", clouds.source);
  for (std::size_t i = 0; i < plan.size(); ++i) {
    const std::size_t centre = plan[i].centre;
    localizer::Place place = read_path_place(clouds, plan[i], merged ? config.range_m : 0.0f);
    const long frame = clouds.frame[centre];
    place.id = static_cast<uint32_t>(frame >= 0 ? frame : static_cast<long>(i));
    if (i > 0 && place.id <= builder.db().place_id.back())
      place.id = builder.db().place_id.back() + 1;  // ids ascend whatever the frames say
    builder.add_place(place, clouds.T_world_sensor[centre].translation().cast<float>(), pool);
    if (progress) progress(i + 1, plan.size());
  }
  CloudMap out;
  out.fit_level_m2 = store_fit_level(builder, pool);
  out.stats = builder.stats();
  out.db = builder.take();
  return out;
}

}  // namespace ishot::workflow
