#include "workflow/posed_clouds.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "workflow/map_inputs.hpp"

namespace ishot::workflow {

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
  throw InputError(option + ": " + text + " is not a frame number");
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
    if (last < first) throw InputError(option + ": range " + item + " runs backwards");
    out.ranges.emplace_back(first, last);
  }
  if (out.single.empty() && out.ranges.empty()) {
    throw InputError(option + ": no frame given");
  }
  return out;
}

std::vector<PosedCloudFile> list_posed_clouds(const PosedCloudOptions& o,
                                              const CloudFormatOptions& f,
                                              const std::string& prefix) {
  const std::string clouds_opt = "--" + prefix + "clouds", poses_opt = "--" + prefix + "poses";
  if (o.poses.empty()) throw InputError(clouds_opt + " needs " + poses_opt + " FILE");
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
      throw InputError(ids_opt + " has " + std::to_string(id_of_line.size()) + " ids for " +
                       std::to_string(poses.size()) + " poses");
    }
    for (const fs::path& file : files) {
      const auto n = stem_number(file);
      const auto it = n ? std::find(id_of_line.begin(), id_of_line.end(), *n) : id_of_line.end();
      if (it == id_of_line.end()) {
        throw InputError(file.string() + ": no pose line for this frame in " + ids_opt);
      }
      add(file, *n, poses[static_cast<std::size_t>(it - id_of_line.begin())]);
    }
  } else {
    if (files.size() != poses.size()) {
      throw InputError(clouds_opt + " has " + std::to_string(files.size()) + " clouds but " +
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
        throw InputError(only_opt + ": frame " + std::to_string(frame) + " is not in " +
                         clouds_opt);
      }
    }
    if (out.empty()) throw InputError(only_opt + ": no cloud of " + clouds_opt + " selected");
  }
  return out;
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

CloudSequence file_sequence(const std::vector<PosedCloudFile>& clouds, CloudFormat format,
                            std::string source) {
  CloudSequence seq;
  seq.source = std::move(source);
  for (const PosedCloudFile& c : clouds) {
    seq.frame.push_back(c.frame);
    seq.t_s.push_back(c.t_s);
    seq.T_world_sensor.push_back(c.T_world_sensor);
  }
  std::vector<std::filesystem::path> files;
  for (const PosedCloudFile& c : clouds) files.push_back(c.file);
  seq.read = [files = std::move(files), format](std::size_t i) {
    return read_cloud(files.at(i), format);
  };
  return seq;
}

}  // namespace ishot::workflow
