#pragma once
// Top-down pictures (PNG, report/top_down.hpp) of a place database and of one localization, for
// a person to see at a glance what the localizer had and what it did. Drawn on the ground plane
// the places' sensors stood on (the mean of their up axes), so a KITTI map, whose world is
// cam0's (y down), is seen from above as the simulator's and the yard's maps are. Setup-time
// code: allocates; throws report::TopDownError / PngError.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/place_db/place_db.hpp"

namespace ishot::workflow {

struct PictureConfig {
  // Scale [px/m]; 0 = the area's longer side at about 900 px (1..20 px/m). Either way lowered
  // so that the longer side stays within max_side_px.
  double px_per_m = 0.0;
  int max_side_px = 1800;               // of the map area
  std::size_t max_scan_points = 30000;  // a scan is drawn with at most this many points (evenly)
  double view_radius_m = 45.0;          // localize: the area around the poses and the top places
};

// The map: voxels shaded by intensity, keypoints, the places' path and centres (some labelled
// with their ids), a scale bar and a legend with the counts.
void write_map_picture(const localizer::PlaceDbView& db, const std::filesystem::path& out,
                       const std::string& title, const PictureConfig& config = {});

// One scan's localization: the map around the accepted pose, the truth and the vote's top places
// (rings sized by posterior, labelled with id and posterior), the scan's points at the accepted
// pose and at the truth where known with the map's place nearest the truth, and a legend with
// the status, the gates' measures and the refusals. `scan` in its base frame, as given to
// localize().
void write_localize_picture(const localizer::PlaceDbView& db, const localizer::Cloud& scan,
                            const localizer::LocalizeResult& result,
                            const std::optional<Eigen::Isometry3d>& truth_map_base,
                            const std::filesystem::path& out, const std::string& title,
                            const PictureConfig& config = {});

}  // namespace ishot::workflow
