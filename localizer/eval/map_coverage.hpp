#pragma once
// How much of a query the map has seen: the share of the query's points (within the localizer's
// range cut around its sensor) that lie within radius_m of any of the map's stored voxels when
// the query is put at its true pose. A query that stands where the mapping drive stood scores
// ~0.9-1; one that looks at what the map never saw scores what it shares. Used to bin the
// localization results by coverage (partial overlap is where verification is hardest).
// The index holds every voxel of every place (world frame); queries are const and thread-safe.
#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"
#include "localizer/place_db/place_db.hpp"

namespace ishot::localizer {

struct MapCoverageConfig {
  float radius_m = 0.3f;  // a point is covered within this distance of a map voxel
  float max_range_m =
      kDescriptionRangeM;          // only query points within this of the viewpoint (0 = all)
  std::size_t max_points = 20000;  // every k-th query point, at most this many (0 = all)
};

class MapCoverage {
 public:
  // Copies the database's voxels (the view may go afterwards).
  explicit MapCoverage(const PlaceDbView& db, const MapCoverageConfig& config = {});
  ~MapCoverage();
  MapCoverage(const MapCoverage&) = delete;
  MapCoverage& operator=(const MapCoverage&) = delete;

  // `scan` in its base frame, `viewpoint` = its sensor origin there, T_world_base its true pose.
  // NaN when the scan has no finite point within range.
  [[nodiscard]] double of(const Cloud& scan, const Eigen::Vector3f& viewpoint,
                          const Eigen::Isometry3d& T_world_base) const;

 private:
  struct Index;
  MapCoverageConfig config_;
  std::unique_ptr<Index> index_;
};

}  // namespace ishot::localizer
