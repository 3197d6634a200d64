#include "tools/posed_cloud_options.hpp"

#include <CLI/CLI.hpp>

namespace ishot::tools {

void add_posed_cloud_options(CLI::App& cmd, workflow::PosedCloudOptions& o,
                             const std::string& prefix) {
  const std::string what = prefix.empty() ? "one place each" : "the queries";
  cmd.add_option("--" + prefix + "clouds", o.clouds,
                 "Folder of clouds (" + what + ", sensor frame), sorted by name");
  cmd.add_option("--" + prefix + "poses", o.poses,
                 "Poses of those clouds (T_world_sensor, or cam0's for KITTI), one line each");
  cmd.add_option("--" + prefix + "frame-ids", o.frame_ids,
                 "Frame number of each pose line (real-scans: frame_ids.txt); clouds are matched "
                 "by their file name's number");
  cmd.add_option("--" + prefix + "only", o.only,
                 "Frames to use: numbers and inclusive ranges, e.g. 0,94,198 or 111-143");
}

void add_cloud_format_options(CLI::App& cmd, workflow::CloudFormatOptions& o) {
  cmd.add_option("--cloud-format", o.cloud_format, "kitti (.bin), pcd or ply")
      ->capture_default_str();
  cmd.add_option("--pose-format", o.pose_format,
                 "kitti (12 values [R|t]) or tum (t x y z qx qy qz qw)")
      ->capture_default_str();
  cmd.add_option("--kitti-calib", o.kitti_calib,
                 "KITTI calib.txt: its Tr (velodyne -> cam0) turns cam0 poses into LiDAR poses");
}

}  // namespace ishot::tools
