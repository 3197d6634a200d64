// ishot build-map: the place database (paper Sec. III-B / IV-B) from a mapping drive or from
// posed point clouds (docs/localization.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "config/intensity_lut_yaml.hpp"
#include "localizer/place_db/place_db.hpp"
#include "localizer/places/path_places.hpp"
#include "platform/clock.hpp"
#include "platform/worker_pool.hpp"
#include "tools/commands.hpp"
#include "tools/posed_cloud_options.hpp"
#include "workflow/cloud_map.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/posed_clouds.hpp"
#include "workflow/recording_map.hpp"

namespace ishot::tools {

namespace {

namespace fs = std::filesystem;

struct Options {
  std::string recording, mount, trajectory, intensity;
  workflow::PosedCloudOptions clouds;
  workflow::CloudFormatOptions format;
  localizer::PathPlaceConfig path;  // --place-spacing-m, --place-window-m
  float intensity_scale = 0.0f;     // 0: from the map's own intensities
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

// The map's fit level (workflow::store_fit_level), said on stderr.
void report_fit_level(const std::optional<double>& level) {
  if (!level) {
    std::fprintf(stderr, "build-map: no pair of places to measure the map's fit level\n");
    return;
  }
  std::fprintf(stderr, "build-map: fit level of the places (median ICP residual) %.6g m^2\n",
               *level);
}

// The recording's files: the folder's unless --mount / --trajectory name others.
workflow::RecordingMapInputs recording_inputs(const Options& o) {
  const fs::path dir(o.recording);
  workflow::RecordingMapInputs in;
  in.pcap = dir / "drive.pcap";
  in.mount = o.mount.empty() ? dir / "mount.yaml" : fs::path(o.mount);
  in.trajectory = o.trajectory.empty() ? dir / "trajectory.tum" : fs::path(o.trajectory);
  workflow::require_file(in.pcap, "--recording");
  workflow::require_file(in.mount, o.mount.empty() ? "--recording" : "--mount");
  workflow::require_file(in.trajectory, o.trajectory.empty() ? "--recording" : "--trajectory");
  in.intensity_scale = o.intensity_scale;
  return in;
}

void run(const Options& o) {
  const bool from_recording = !o.recording.empty();
  if (from_recording == !o.clouds.clouds.empty()) {
    throw workflow::InputError("give either --recording DIR or --clouds DIR with --poses FILE");
  }
  if (o.threads < 1 || o.threads > 256) throw workflow::InputError("--threads must be 1..256");
  if (o.out.empty()) throw workflow::InputError("--out is required");
  std::optional<calib::IntensityLut> lut;
  if (!o.intensity.empty()) {
    workflow::require_file(o.intensity, "--intensity");
    lut = config::read_intensity_lut(o.intensity);
  }
  platform::WorkerPool pool(platform::ThreadFactory{}, {o.threads, "ishot-map", -1});
  const int64_t start_ns = platform::monotonic_ns();
  const auto seconds = [start_ns] {
    return static_cast<double>(platform::monotonic_ns() - start_ns) * 1e-9;
  };

  if (from_recording) {
    workflow::RecordingMapInputs in = recording_inputs(o);
    in.lut = lut ? &*lut : nullptr;
    std::fprintf(stderr, "build-map: assembling %s into places (%s)\n", in.pcap.c_str(),
                 lut ? "ISHOT-C, calibrated intensity" : "ISHOT, raw intensity: no --intensity");
    const workflow::RecordingMap map = workflow::build_recording_map(in, pool, progress);
    report_fit_level(map.fit_level_m2);
    write_place_db(map.db, o.out);
    const auto& s = map.stats;
    std::printf(
        "build-map: %zu places (%zu empty) from %llu points, %zu voxels, %zu keypoints (%zu "
        "ISHOT ok, %zu SHOT ok); prepare %.1f s, describe %.1f s, total %.1f s; %s (%llu bytes)\n",
        s.places, s.empty_places, static_cast<unsigned long long>(map.points), s.voxels,
        s.keypoints, s.ishot_ok, s.shot_ok, s.prepare_s, s.describe_s, seconds(), o.out.c_str(),
        static_cast<unsigned long long>(fs::file_size(o.out)));
    return;
  }

  // --- Posed clouds: places along the clouds' path (one cloud each with a window of 0).
  if (lut)
    throw workflow::InputError("--intensity applies to recordings (per-beam LUT), not --clouds");
  const std::vector<workflow::PosedCloudFile> clouds =
      workflow::list_posed_clouds(o.clouds, o.format, "");
  workflow::CloudMapConfig map_config;
  map_config.path = o.path;
  map_config.intensity_scale = o.intensity_scale;
  const workflow::CloudMap map = workflow::build_cloud_map(
      workflow::file_sequence(clouds, workflow::parse_cloud_format(o.format.cloud_format),
                              o.clouds.clouds),
      map_config, pool, progress);
  report_fit_level(map.fit_level_m2);
  write_place_db(map.db, o.out);
  const auto& s = map.stats;
  std::printf(
      "build-map: %zu places from %zu clouds, %zu voxels, %zu keypoints (%zu ISHOT ok, %zu SHOT "
      "ok); prepare %.1f s, describe %.1f s, total %.1f s; %s (%llu bytes)\n",
      s.places, clouds.size(), s.voxels, s.keypoints, s.ishot_ok, s.shot_ok, s.prepare_s,
      s.describe_s, seconds(), o.out.c_str(),
      static_cast<unsigned long long>(fs::file_size(o.out)));
}

}  // namespace

void add_build_map_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "build-map",
      "Build the place database (paper Sec. III-B): the mapping drive deskewed into the world "
      "frame and cut into places along its trajectory (centres 5 m apart, +-5 s of points, 40 m "
      "range, 0.4 m voxels), or from posed clouds (--clouds: one place per cloud, or with "
      "--place-window-m the clouds along the path merged, a centre every --place-spacing-m); "
      "per place normals, ISS-BR "
      "keypoints, ISHOT (ISHOT-C with --intensity) for voting and SHOT for verification, radius "
      "7 m, and the voxels with normals for ICP, in one checksummed file, with the map's fit "
      "level (median ICP residual of place pairs 4-15 m and 12 s apart, m^2: the localizer's "
      "search gate is relative to it). Exit code 2 on bad input");
  cmd->add_option("--recording", o->recording,
                  "Map folder: drive.pcap, mount.yaml, trajectory.tum (T_world_base)");
  cmd->add_option("--mount", o->mount, "Mount YAML instead of the folder's mount.yaml");
  cmd->add_option("--trajectory", o->trajectory, "TUM trajectory instead of trajectory.tum");
  cmd->add_option("--intensity", o->intensity,
                  "Intensity LUT YAML (ishot calibrate-intensity): ISHOT-C on calibrated "
                  "intensity; without it ISHOT on raw intensity");
  add_posed_cloud_options(*cmd, o->clouds, "");
  add_cloud_format_options(*cmd, o->format);
  cmd->add_option("--place-spacing-m", o->path.spacing_m,
                  "--clouds: path distance between place centres [m] (with --place-window-m > 0)")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  cmd->add_option("--place-window-m", o->path.window_m,
                  "--clouds: each place merges the clouds within this path distance of its centre "
                  "[m], each cut at 40 m around its own sensor; 0 = one place per cloud")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--intensity-scale", o->intensity_scale,
                  "ISHOT intensity difference mapped to the last bin [intensity units] "
                  "(default: 100 for a recording's VLP-16 bytes; for --clouds the 99.9th "
                  "percentile of the clouds' intensities, stored in the database)");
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
