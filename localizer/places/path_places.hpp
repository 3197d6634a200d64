#pragma once
// Places cut from a posed cloud sequence (scans with poses, e.g. a real data set's frames) the
// way PlaceCutter cuts a recording (paper Sec. III-B): a centre every spacing_m of travelled
// path, each place made of the clouds whose path position lies within window_m of its centre's.
// Only the plan (which clouds make which place); reading and merging the clouds is the caller's.
// A window of 0 keeps one cloud per place, every cloud.
#include <cstddef>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace ishot::localizer {

struct PathPlaceConfig {
  float spacing_m = 5.0f;  // travelled distance between consecutive centres (> 0)
  float window_m = 0.0f;   // a place takes the clouds within this path distance of its centre
};

struct PathPlace {
  std::size_t centre = 0;            // the cloud whose pose is the place's pose
  std::vector<std::size_t> members;  // clouds of the place, ascending (the centre among them)
};

// `positions`: the clouds' sensor positions in sequence order (m). Centres: the first cloud,
// then the cloud nearest each further multiple of spacing_m along the path (one place per cloud
// at most). Throws std::invalid_argument on a bad config or a non-finite position.
[[nodiscard]] std::vector<PathPlace> plan_path_places(std::span<const Eigen::Vector3d> positions,
                                                      const PathPlaceConfig& config);

}  // namespace ishot::localizer
