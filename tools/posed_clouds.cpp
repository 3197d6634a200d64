#include "tools/posed_clouds.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "localizer/features/intensity_scale.hpp"
#include "tools/map_inputs.hpp"

namespace ishot::tools {

namespace fs = std::filesystem;

namespace {

std::optional<long> stem_number(const fs::path& p) {
  const std::string stem = p.stem().string();
  if (stem.empty() || stem.size() > 15 ||
      !std::all_of(stem.begin(), stem.end(), [](unsigned char c) { return std::isdigit(c); })) {
    return std::nullopt;
  }
  return std::stol(stem);
}

long parse_frame(const std::string& text, const std::string& option) {
  try {
    std::size_t used = 0;
    const long v = std::stol(text, &used);
    if (used == text.size()) return v;
  } catch (const std::exception&) {
  }
  throw ToolInputError(option + ": " + text + " is not a frame number");
}

std::vector<long> read_frame_ids(const fs::path& path, const std::string& option) {
  require_file(path, option);
  std::ifstream ids(path);
  std::vector<long> out;
  std::string line;
  for (int number = 1; std::getline(ids, line); ++number) {
    if (line.empty()) continue;
    out.push_back(parse_frame(line, option + " line " + std::to_string(number)));
  }
  return out;
}

}  // namespace

bool FrameSelection::contains(long frame) const {
  if (std::find(single.begin(), single.end(), frame) != single.end()) return true;
  return std::any_of(ranges.begin(), ranges.end(),
                     [frame](const auto& r) { return frame >= r.first && frame <= r.second; });
}

FrameSelection parse_frame_selection(const std::string& text, const std::string& option) {
  FrameSelection out;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ',');) {
    if (item.empty()) continue;
    const std::size_t dash = item.find('-', 1);  // not a leading minus sign
    if (dash == std::string::npos) {
      out.single.push_back(parse_frame(item, option));
      continue;
    }
    const long first = parse_frame(item.substr(0, dash), option);
    const long last = parse_frame(item.substr(dash + 1), option);
    if (last < first) throw ToolInputError(option + ": range " + item + " runs backwards");
    out.ranges.emplace_back(first, last);
  }
  if (out.single.empty() && out.ranges.empty()) {
    throw ToolInputError(option + ": no frame given");
  }
  return out;
}

void add_posed_cloud_options(CLI::App& cmd, PosedCloudOptions& o, const std::string& prefix) {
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

void add_cloud_format_options(CLI::App& cmd, CloudFormatOptions& o) {
  cmd.add_option("--cloud-format", o.cloud_format, "kitti (.bin), pcd or ply")
      ->capture_default_str();
  cmd.add_option("--pose-format", o.pose_format,
                 "kitti (12 values [R|t]) or tum (t x y z qx qy qz qw)")
      ->capture_default_str();
  cmd.add_option("--kitti-calib", o.kitti_calib,
                 "KITTI calib.txt: its Tr (velodyne -> cam0) turns cam0 poses into LiDAR poses");
}

std::vector<PosedCloudFile> list_posed_clouds(const PosedCloudOptions& o,
                                              const CloudFormatOptions& f,
                                              const std::string& prefix) {
  const std::string clouds_opt = "--" + prefix + "clouds", poses_opt = "--" + prefix + "poses";
  if (o.poses.empty()) throw ToolInputError(clouds_opt + " needs " + poses_opt + " FILE");
  const CloudFormat cloud_format = parse_cloud_format(f.cloud_format);
  const PoseFormat pose_format = parse_pose_format(f.pose_format);
  require_file(o.poses, poses_opt);
  const std::vector<fs::path> files = list_clouds(o.clouds, cloud_format);
  const std::vector<FilePose> poses = read_poses(o.poses, pose_format);
  Eigen::Isometry3d T_pose_sensor = Eigen::Isometry3d::Identity();
  if (!f.kitti_calib.empty()) {
    require_file(f.kitti_calib, "--kitti-calib");
    T_pose_sensor = read_kitti_calib(f.kitti_calib);
  } else if (pose_format == PoseFormat::kKitti && cloud_format == CloudFormat::kKitti) {
    std::fprintf(stderr,
                 "warning: KITTI poses are cam0's; without --kitti-calib calib.txt the clouds are "
                 "placed as if the LiDAR were the camera\n");
  }
  std::vector<PosedCloudFile> out;
  const auto add = [&](const fs::path& file, long frame, const FilePose& pose) {
    out.push_back({file, frame, pose.t_s, pose.T * T_pose_sensor});
  };
  if (!o.frame_ids.empty()) {
    const std::string ids_opt = "--" + prefix + "frame-ids";
    const std::vector<long> id_of_line = read_frame_ids(o.frame_ids, ids_opt);
    if (id_of_line.size() != poses.size()) {
      throw ToolInputError(ids_opt + " has " + std::to_string(id_of_line.size()) + " ids for " +
                           std::to_string(poses.size()) + " poses");
    }
    for (const fs::path& file : files) {
      const auto n = stem_number(file);
      const auto it = n ? std::find(id_of_line.begin(), id_of_line.end(), *n) : id_of_line.end();
      if (it == id_of_line.end()) {
        throw ToolInputError(file.string() + ": no pose line for this frame in " + ids_opt);
      }
      add(file, *n, poses[static_cast<std::size_t>(it - id_of_line.begin())]);
    }
  } else {
    if (files.size() != poses.size()) {
      throw ToolInputError(clouds_opt + " has " + std::to_string(files.size()) + " clouds but " +
                           poses_opt + " " + std::to_string(poses.size()) + " poses (or give --" +
                           prefix + "frame-ids)");
    }
    for (std::size_t i = 0; i < files.size(); ++i) {
      add(files[i], stem_number(files[i]).value_or(static_cast<long>(i)), poses[i]);
    }
  }
  if (!o.only.empty()) {
    const std::string only_opt = "--" + prefix + "only";
    const FrameSelection keep = parse_frame_selection(o.only, only_opt);
    std::erase_if(out, [&](const PosedCloudFile& p) { return !keep.contains(p.frame); });
    for (long frame : keep.single) {
      if (std::none_of(out.begin(), out.end(),
                       [frame](const PosedCloudFile& p) { return p.frame == frame; })) {
        throw ToolInputError(only_opt + ": frame " + std::to_string(frame) + " is not in " +
                             clouds_opt);
      }
    }
    if (out.empty()) throw ToolInputError(only_opt + ": no cloud of " + clouds_opt + " selected");
  }
  return out;
}

localizer::Place read_path_place(const std::vector<PosedCloudFile>& clouds,
                                 const localizer::PathPlace& plan, CloudFormat format,
                                 float cut_range_m) {
  const PosedCloudFile& centre = clouds.at(plan.centre);
  localizer::Place place;
  place.center_t_ns = static_cast<int64_t>(std::llround(centre.t_s * 1e9));
  place.T_world_base = centre.T_world_sensor;
  const float cut2 = cut_range_m * cut_range_m;
  for (std::size_t member : plan.members) {
    const localizer::Cloud sensor = read_cloud(clouds.at(member).file, format);
    const Eigen::Isometry3f T = clouds[member].T_world_sensor.cast<float>();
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

std::string query_set_name(const PosedCloudOptions& o, const std::string& name) {
  if (!name.empty()) return name;
  const std::string folder = fs::path(o.clouds).lexically_normal().filename().string();
  return folder.empty() ? "clouds" : folder;
}

std::function<ScanCloud()> posed_cloud_loader(const PosedCloudFile& c, CloudFormat format) {
  return [c, format] {
    ScanCloud scan;
    scan.cloud = read_cloud(c.file, format);
    return scan;
  };
}

float cloud_intensity_scale(const std::vector<PosedCloudFile>& clouds, CloudFormat format,
                            std::size_t max_clouds) {
  if (clouds.empty() || max_clouds == 0) throw ToolInputError("no clouds for the intensity scale");
  const std::size_t stride = (clouds.size() + max_clouds - 1) / max_clouds;
  std::vector<float> intensities;
  for (std::size_t i = 0; i < clouds.size(); i += stride) {
    const localizer::Cloud cloud = read_cloud(clouds[i].file, format);
    intensities.insert(intensities.end(), cloud.intensity.begin(), cloud.intensity.end());
  }
  try {
    return localizer::intensity_scale_from(intensities);
  } catch (const std::invalid_argument& e) {
    throw ToolInputError(std::string("the map's clouds: ") + e.what() + "; give --intensity-scale");
  }
}

}  // namespace ishot::tools
