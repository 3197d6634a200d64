#pragma once
// Posed cloud sequences from files (maps and queries that are not recordings, e.g. the real scans
// in ../shared/data/real-scans): a folder of clouds paired with a pose file, either line by line
// in name order or by a frame-id file (one frame number per pose line, matched to the clouds'
// file-name numbers), optionally narrowed to some frames. The options are the same for
// `build-map` (--clouds, --poses, ...) and for the queries of `eval-localization` and
// `eval-descriptors` (--query-clouds, --query-poses, ...); --cloud-format, --pose-format and
// --kitti-calib are shared. Every problem throws InputError naming the option.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "workflow/cloud_files.hpp"
#include "workflow/cloud_map.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::workflow {

struct PosedCloudOptions {
  std::string clouds, poses, frame_ids, only;  // prefixed options (see add_posed_cloud_options)
};
struct CloudFormatOptions {
  std::string cloud_format = "kitti", pose_format = "kitti", kitti_calib;
};

struct PosedCloudFile {
  std::filesystem::path file;
  long frame = 0;    // the file name's number, else its position in name order
  double t_s = 0.0;  // the pose's time (TUM), else its line index
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();  // pose * Tr (KITTI calib)
};

// The selected clouds with their sensor poses, in name order. `prefix` names the options in
// messages. Warns on stderr when KITTI (cam0) poses come without --kitti-calib.
[[nodiscard]] std::vector<PosedCloudFile> list_posed_clouds(const PosedCloudOptions& o,
                                                            const CloudFormatOptions& f,
                                                            const std::string& prefix);

// The query side (eval-localization, eval-descriptors): the set key of --query-clouds
// (--query-name, else the folder's name, else "clouds"), and a loader of one cloud as a scan
// (its sensor frame is the base frame, viewpoint at the origin).
[[nodiscard]] std::string query_set_name(const PosedCloudOptions& o, const std::string& name);
[[nodiscard]] std::function<ScanCloud()> posed_cloud_loader(const PosedCloudFile& c,
                                                            CloudFormat format);

// The clouds as a sequence read from their files on demand (workflow/cloud_map.hpp).
[[nodiscard]] CloudSequence file_sequence(const std::vector<PosedCloudFile>& clouds,
                                          CloudFormat format, std::string source);

// "0,94,198" or ranges "111-175,180": the frames listed. A range keeps the frames found in it;
// a single number must be found (list_posed_clouds checks).
struct FrameSelection {
  std::vector<long> single;
  std::vector<std::pair<long, long>> ranges;  // inclusive
  [[nodiscard]] bool contains(long frame) const;
};
[[nodiscard]] FrameSelection parse_frame_selection(const std::string& text,
                                                   const std::string& option);

}  // namespace ishot::workflow
