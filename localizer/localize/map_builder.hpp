#pragma once
// The place database of the paper's Sec. III-B / IV-B ("Global Places Database"): every map place
// (the PlaceCutter's output, or one world-frame cloud per pose) prepared exactly like a query scan
// (range cut around the viewpoint, 0.4 m voxels, normals facing the place's centre sensor
// position, ISS-BR), then described twice: ISHOT for the place voting (ISHOT-C, i.e. calibrated
// intensity, when the places carry it: the product's choice, paper Sec. III-A) and SHOT for the
// geometric verification (Sec. IV-F); the voxels with normals are kept for ICP.
// The feature parameters are written into the database's metadata (feature_config_from_db reads
// them back), so that a query is always described with the map's own settings.
// Not thread-safe; the caller's pool does the parallel work. Allocates while the database grows.
#include <cstddef>
#include <string>

#include <Eigen/Geometry>

#include "localizer/features/extract.hpp"
#include "localizer/place_db/place_db.hpp"
#include "localizer/places/place_cut.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

struct MapBuildConfig {
  FeatureConfig features;  // max_range_m: 0 for cut places (the cut already applied 40 m)
  IntensityChannel intensity = IntensityChannel::kCalibrated;  // kRaw: plain ISHOT
};

// Section names in the database: the voting descriptor is "ishot-c" or "ishot" (by channel).
inline constexpr const char* kVerifySection = "shot";
[[nodiscard]] const char* voting_section(IntensityChannel intensity) noexcept;

struct MapBuildStats {
  std::size_t places = 0, empty_places = 0;  // empty: no points, stored with no keypoints
  std::size_t voxels = 0, keypoints = 0, ishot_ok = 0, shot_ok = 0;
  double prepare_s = 0.0, describe_s = 0.0;  // wall-clock, summed over places
};

class MapBuilder {
 public:
  // Throws std::invalid_argument on a bad feature config.
  explicit MapBuilder(const MapBuildConfig& config);

  // Appends one place. `viewpoint_world`: the sensor position at the place's centre (normals
  // face it; the range cut is around it). kCalibrated needs place.intensity_calibrated parallel
  // to place.cloud (throws std::invalid_argument otherwise).
  void add_place(const Place& place, const Eigen::Vector3f& viewpoint_world,
                 platform::WorkerPool& pool);
  // Adds `key=value` to the metadata (e.g. the source recording); keys of the builder's own are
  // rejected with std::invalid_argument.
  void add_metadata(const std::string& key, const std::string& value);

  [[nodiscard]] const PlaceDb& db() const noexcept { return db_; }
  [[nodiscard]] PlaceDb take() noexcept { return std::move(db_); }
  [[nodiscard]] const MapBuildStats& stats() const noexcept { return stats_; }

 private:
  MapBuildConfig config_;
  PlaceDb db_;
  PreparedCloud prepared_;
  DescriptorBlock ishot_, shot_;
  MapBuildStats stats_;
};

// The FeatureConfig a database was built with (its metadata), starting from `base` for anything
// the metadata does not state; also the voting channel. Throws PlaceDbError ("metadata") when a
// value does not parse or the voting section is missing.
struct DbFeatures {
  FeatureConfig features;
  IntensityChannel intensity = IntensityChannel::kRaw;
};
[[nodiscard]] DbFeatures feature_config_from_db(const PlaceDbView& db,
                                                const FeatureConfig& base = {});

}  // namespace ishot::localizer
