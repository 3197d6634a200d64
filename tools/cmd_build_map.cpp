// ishot build-map: the place database (paper Sec. III-B / IV-B) from a mapping drive or from
// posed point clouds (docs/localization.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/trajectory.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/place_db/place_db.hpp"
#include "platform/clock.hpp"
#include "platform/worker_pool.hpp"
#include "tools/cloud_files.hpp"
#include "tools/commands.hpp"
#include "tools/map_inputs.hpp"

namespace ishot::tools {

namespace {

namespace fs = std::filesystem;

struct Options {
  std::string recording, mount, trajectory, intensity;
  std::string clouds, poses, cloud_format = "kitti", pose_format = "kitti", kitti_calib;
  std::string frame_ids, only;
  float intensity_scale = 0.0f;  // 0: by source (100 raw VLP-16, 1 for KITTI reflectance)
  std::string out;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
};

void progress(std::size_t done, std::size_t total) {
  constexpr int kWidth = 30;
  const int filled = total > 0 ? static_cast<int>(kWidth * done / total) : kWidth;
  std::fprintf(stderr, "\rbuild-map: place %zu/%zu [%.*s%*s]", done, total, filled,
               "==============================", kWidth - filled, "");
  if (done == total) std::fprintf(stderr, "\n");
}

// "0,94,198" -> {0, 94, 198}
std::vector<long> parse_list(const std::string& text) {
  std::vector<long> out;
  std::stringstream s(text);
  for (std::string item; std::getline(s, item, ',');) {
    if (item.empty()) continue;
    try {
      std::size_t used = 0;
      out.push_back(std::stol(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw ToolInputError("--only: " + item + " is not a frame number");
    }
  }
  return out;
}

std::optional<long> stem_number(const fs::path& p) {
  const std::string stem = p.stem().string();
  if (stem.empty() || !std::all_of(stem.begin(), stem.end(), ::isdigit)) return std::nullopt;
  return std::stol(stem);
}

void run(const Options& o) {
  const bool from_recording = !o.recording.empty();
  if (from_recording == !o.clouds.empty()) {
    throw ToolInputError("give either --recording DIR or --clouds DIR with --poses FILE");
  }
  if (o.threads < 1 || o.threads > 256) throw ToolInputError("--threads must be 1..256");
  if (o.out.empty()) throw ToolInputError("--out is required");
  std::optional<calib::IntensityLut> lut;
  if (!o.intensity.empty()) {
    require_file(o.intensity, "--intensity");
    lut = config::read_intensity_lut(o.intensity);
  }
  localizer::MapBuildConfig config;
  config.intensity =
      lut ? localizer::IntensityChannel::kCalibrated : localizer::IntensityChannel::kRaw;
  platform::WorkerPool pool(platform::ThreadFactory{}, {o.threads, "ishot-map", -1});
  const int64_t start_ns = platform::monotonic_ns();

  if (from_recording) {
    const fs::path dir(o.recording);
    const fs::path pcap = dir / "drive.pcap";
    const fs::path mount_path = o.mount.empty() ? dir / "mount.yaml" : fs::path(o.mount);
    const fs::path trajectory_path =
        o.trajectory.empty() ? dir / "trajectory.tum" : fs::path(o.trajectory);
    require_file(pcap, "--recording");
    require_file(mount_path, o.mount.empty() ? "--recording" : "--mount");
    require_file(trajectory_path, o.trajectory.empty() ? "--recording" : "--trajectory");
    if (o.intensity_scale > 0.0f) config.features.ishot.intensity_scale = o.intensity_scale;
    config.features.max_range_m = 0.0f;  // the place cut already dropped points beyond 40 m
    const calib::MountModel mount = config::read_mount_yaml(mount_path);
    const calib::Trajectory trajectory = calib::read_tum(trajectory_path);
    std::fprintf(stderr, "build-map: assembling %s into places (%s)\n", pcap.c_str(),
                 lut ? "ISHOT-C, calibrated intensity" : "ISHOT, raw intensity: no --intensity");
    const MapDrive drive =
        cut_map_drive(pcap, mount, trajectory, lut ? &*lut : nullptr, localizer::PlaceCutConfig{});
    if (drive.points == 0) throw ToolInputError("--recording: the drive assembled no points");
    localizer::MapBuilder builder(config);
    builder.add_metadata("source", pcap.string());
    const Eigen::Vector3d sensor_in_base = mount.T_base_mount.translation();
    for (std::size_t i = 0; i < drive.places.size(); ++i) {
      const localizer::Place& place = drive.places[i];
      builder.add_place(place, (place.T_world_base * sensor_in_base).cast<float>(), pool);
      progress(i + 1, drive.places.size());
    }
    write_place_db(builder.db(), o.out);
    const auto& s = builder.stats();
    std::printf(
        "build-map: %zu places (%zu empty) from %llu points, %zu voxels, %zu keypoints (%zu "
        "ISHOT ok, %zu SHOT ok); prepare %.1f s, describe %.1f s, total %.1f s; %s (%llu bytes)\n",
        s.places, s.empty_places, static_cast<unsigned long long>(drive.points), s.voxels,
        s.keypoints, s.ishot_ok, s.shot_ok, s.prepare_s, s.describe_s,
        static_cast<double>(platform::monotonic_ns() - start_ns) * 1e-9, o.out.c_str(),
        static_cast<unsigned long long>(fs::file_size(o.out)));
    return;
  }

  // --- Posed clouds: one place per cloud, in its pose's frame moved into the world.
  if (lut) throw ToolInputError("--intensity applies to recordings (per-beam LUT), not --clouds");
  if (o.poses.empty()) throw ToolInputError("--clouds needs --poses FILE");
  const CloudFormat cloud_format = parse_cloud_format(o.cloud_format);
  const PoseFormat pose_format = parse_pose_format(o.pose_format);
  require_file(o.poses, "--poses");
  std::vector<fs::path> files = list_clouds(o.clouds, cloud_format);
  std::vector<FilePose> poses = read_poses(o.poses, pose_format);
  Eigen::Isometry3d T_pose_sensor = Eigen::Isometry3d::Identity();
  if (!o.kitti_calib.empty()) {
    require_file(o.kitti_calib, "--kitti-calib");
    T_pose_sensor = read_kitti_calib(o.kitti_calib);
  } else if (pose_format == PoseFormat::kKitti) {
    std::fprintf(stderr,
                 "build-map: warning: KITTI poses are cam0's; without --kitti-calib calib.txt the "
                 "clouds are placed as if the LiDAR were the camera\n");
  }
  // Pair clouds and poses: by --frame-ids (one id per pose line) or in sorted order.
  std::vector<std::pair<fs::path, FilePose>> pairs;
  if (!o.frame_ids.empty()) {
    require_file(o.frame_ids, "--frame-ids");
    std::ifstream ids(o.frame_ids);
    std::vector<long> id_of_line;
    for (std::string line; std::getline(ids, line);) {
      if (!line.empty()) id_of_line.push_back(std::stol(line));
    }
    if (id_of_line.size() != poses.size()) {
      throw ToolInputError("--frame-ids has " + std::to_string(id_of_line.size()) + " ids for " +
                           std::to_string(poses.size()) + " poses");
    }
    for (const fs::path& f : files) {
      const auto n = stem_number(f);
      const auto it = n ? std::find(id_of_line.begin(), id_of_line.end(), *n) : id_of_line.end();
      if (it == id_of_line.end()) {
        throw ToolInputError(f.string() + ": no pose line for this frame in --frame-ids");
      }
      pairs.emplace_back(f, poses[static_cast<std::size_t>(it - id_of_line.begin())]);
    }
  } else {
    if (files.size() != poses.size()) {
      throw ToolInputError("--clouds has " + std::to_string(files.size()) + " clouds but --poses " +
                           std::to_string(poses.size()) + " poses (or give --frame-ids)");
    }
    for (std::size_t i = 0; i < files.size(); ++i) pairs.emplace_back(files[i], poses[i]);
  }
  if (!o.only.empty()) {
    const std::vector<long> keep = parse_list(o.only);
    std::erase_if(pairs, [&](const auto& p) {
      const auto n = stem_number(p.first);
      return !n || std::find(keep.begin(), keep.end(), *n) == keep.end();
    });
    if (pairs.size() != keep.size()) {
      throw ToolInputError("--only: " + std::to_string(keep.size()) + " frames asked, " +
                           std::to_string(pairs.size()) + " found in --clouds");
    }
  }
  config.features.ishot.intensity_scale =
      o.intensity_scale > 0.0f ? o.intensity_scale
                               : (cloud_format == CloudFormat::kKitti ? 1.0f : 100.0f);
  config.features.max_range_m = 40.0f;  // per cloud, around its sensor (paper Sec. IV-B)
  localizer::MapBuilder builder(config);
  builder.add_metadata("source", o.clouds);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const auto& [file, pose] = pairs[i];
    const localizer::Cloud sensor = read_cloud(file, cloud_format);
    const Eigen::Isometry3d T_world_sensor = pose.T * T_pose_sensor;
    const Eigen::Isometry3f T = T_world_sensor.cast<float>();
    localizer::Place place;
    const auto n = stem_number(file);
    place.id = static_cast<uint32_t>(n ? *n : static_cast<long>(i));
    if (i > 0 && place.id <= builder.db().place_id.back())
      place.id = builder.db().place_id.back() + 1;
    place.center_t_ns = static_cast<int64_t>(std::llround(pose.t_s * 1e9));
    place.T_world_base = T_world_sensor;
    place.cloud.reserve(sensor.size());
    for (std::size_t k = 0; k < sensor.size(); ++k) {
      const Eigen::Vector3f p = T * sensor.point(k);
      place.cloud.push_back(p.x(), p.y(), p.z(), sensor.intensity[k]);
    }
    builder.add_place(place, T.translation(), pool);
    progress(i + 1, pairs.size());
  }
  write_place_db(builder.db(), o.out);
  const auto& s = builder.stats();
  std::printf(
      "build-map: %zu places from %zu clouds, %zu voxels, %zu keypoints (%zu ISHOT ok, %zu SHOT "
      "ok); prepare %.1f s, describe %.1f s, total %.1f s; %s (%llu bytes)\n",
      s.places, pairs.size(), s.voxels, s.keypoints, s.ishot_ok, s.shot_ok, s.prepare_s,
      s.describe_s, static_cast<double>(platform::monotonic_ns() - start_ns) * 1e-9, o.out.c_str(),
      static_cast<unsigned long long>(fs::file_size(o.out)));
}

}  // namespace

void add_build_map_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "build-map",
      "Build the place database (paper Sec. III-B): the mapping drive deskewed into the world "
      "frame and cut into places along its trajectory (centres 5 m apart, +-5 s of points, 40 m "
      "range, 0.4 m voxels), or one place per posed cloud (--clouds); per place normals, ISS-BR "
      "keypoints, ISHOT (ISHOT-C with --intensity) for voting and SHOT for verification, radius "
      "7 m, and the voxels with normals for ICP, in one checksummed file. Exit code 2 on bad "
      "input");
  cmd->add_option("--recording", o->recording,
                  "Map folder: drive.pcap, mount.yaml, trajectory.tum (T_world_base)");
  cmd->add_option("--mount", o->mount, "Mount YAML instead of the folder's mount.yaml");
  cmd->add_option("--trajectory", o->trajectory, "TUM trajectory instead of trajectory.tum");
  cmd->add_option("--intensity", o->intensity,
                  "Intensity LUT YAML (ishot calibrate-intensity): ISHOT-C on calibrated "
                  "intensity; without it ISHOT on raw intensity");
  cmd->add_option("--clouds", o->clouds, "Folder of clouds (one place each), sorted by name");
  cmd->add_option("--poses", o->poses, "Poses of the clouds, one line each");
  cmd->add_option("--cloud-format", o->cloud_format, "kitti (.bin), pcd or ply")
      ->capture_default_str();
  cmd->add_option("--pose-format", o->pose_format,
                  "kitti (12 values [R|t]) or tum (t x y z qx qy qz qw)")
      ->capture_default_str();
  cmd->add_option("--kitti-calib", o->kitti_calib,
                  "KITTI calib.txt: its Tr (velodyne -> cam0) turns cam0 poses into LiDAR poses");
  cmd->add_option("--frame-ids", o->frame_ids,
                  "Frame number of each pose line (KITTI real-scans: frame_ids.txt); clouds are "
                  "matched by their file name's number");
  cmd->add_option("--only", o->only, "Comma-separated frame numbers to use (e.g. 0,94,198)");
  cmd->add_option("--intensity-scale", o->intensity_scale,
                  "ISHOT intensity difference mapped to the last bin [intensity units] "
                  "(default: 100 raw VLP-16, 1 for KITTI reflectance)");
  cmd->add_option("--out", o->out, "Database file (e.g. map.ishotdb)")->required();
  cmd->add_option("--threads", o->threads, "Worker threads (default: the machine's cores)")
      ->capture_default_str();
  cmd->callback([o] {
    try {
      run(*o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "\nishot build-map: error: %s\n", e.what());
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace ishot::tools
