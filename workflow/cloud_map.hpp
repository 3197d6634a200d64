#pragma once
// A place database from a posed cloud sequence, stored in files (`ishot build-map --clouds`) or
// in memory (`ishot.build_map` in Python): places along the clouds' path
// (localizer::plan_path_places: a centre every spacing_m; one cloud per place with a window of
// 0, else the clouds within window_m of path merged in the world frame), each cloud cut at
// range_m around its own sensor, then the map's fit level stored (fit_level.hpp).
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/place_db/place_db.hpp"
#include "localizer/places/path_places.hpp"
#include "localizer/places/place_cut.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::workflow {

// Clouds in their sensor frames with the sensors' poses, read one at a time (a sequence of
// files need not fit in memory).
struct CloudSequence {
  std::vector<long> frame;  // place id of a cloud that becomes a place's centre
  std::vector<double> t_s;  // pose time [s]
  std::vector<Eigen::Isometry3d> T_world_sensor;
  std::function<localizer::Cloud(std::size_t index)> read;  // x y z [m], intensity as stored
  std::string source;                                       // stored in the map's metadata
  [[nodiscard]] std::size_t size() const noexcept { return T_world_sensor.size(); }
};

struct CloudMapConfig {
  localizer::PathPlaceConfig path;  // place_spacing_m, place_window_m (0: one cloud per place)
  float intensity_scale = 0.0f;     // ISHOT's last bin [intensity units]; 0: from the clouds
  float range_m = localizer::kDescriptionRangeM;  // each cloud cut around its own sensor
};

struct CloudMap {
  localizer::PlaceDb db;
  localizer::MapBuildStats stats;
  std::optional<double> fit_level_m2;  // nullopt: no pair of places to measure it on
};

// Throws InputError on an empty or inconsistent sequence; the readers' errors pass through.
// `progress(done, total)` after each place when given.
[[nodiscard]] CloudMap build_cloud_map(
    const CloudSequence& clouds, const CloudMapConfig& config, platform::WorkerPool& pool,
    const std::function<void(std::size_t, std::size_t)>& progress = {});

// One place of the path plan: the pose and time of its centre cloud, the points of its member
// clouds in the world frame, each cut first at cut_range_m around its own sensor (0 = no cut).
// The id is left 0 for the caller.
[[nodiscard]] localizer::Place read_path_place(const CloudSequence& clouds,
                                               const localizer::PathPlace& plan, float cut_range_m);

// ISHOT's intensity scale of a map made of these clouds (localizer::intensity_scale_from) over
// the raw intensities of up to max_clouds of them, evenly spread (reading them is the cost).
[[nodiscard]] float cloud_intensity_scale(const CloudSequence& clouds, std::size_t max_clouds = 64);

// Measures how well the builder's places fit each other (localizer::map_fit_residual_m2) and
// stores it for the localizer's gates that are relative to it. nullopt (nothing stored): the
// map has no pair of places to measure.
std::optional<double> store_fit_level(localizer::MapBuilder& builder, platform::WorkerPool& pool);

}  // namespace ishot::workflow
