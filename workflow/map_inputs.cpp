#include "workflow/map_inputs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <span>
#include <sstream>

#include "config/mount_yaml.hpp"
#include "platform/clock.hpp"
#include "workflow/cloud_files.hpp"

namespace ishot::workflow {

namespace fs = std::filesystem;

void require_file(const fs::path& path, const std::string& what) {
  if (!fs::is_regular_file(path)) {
    throw InputError(what + ": " + path.string() + " does not exist (or is not a file)");
  }
}

fs::path default_scan_mount(const fs::path& scan) {
  const fs::path own = fs::path(scan).replace_extension(".mount.yaml");
  return fs::is_regular_file(own) ? own : scan.parent_path() / "mount.yaml";
}

fs::path scan_mount_path(const fs::path& scan, const fs::path& given) {
  const fs::path mount = given.empty() ? default_scan_mount(scan) : given;
  require_file(mount, "--mount (or a mount.yaml beside the scan)");
  return mount;
}

std::vector<GroundTruthScan> read_ground_truth(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open");
  std::string line;
  if (!std::getline(in, line) || line != "scan,x,y,z,qx,qy,qz,qw") {
    throw InputError(path.string() + ": the first line must be scan,x,y,z,qx,qy,qz,qw");
  }
  std::vector<GroundTruthScan> out;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream fields(line);
    GroundTruthScan g;
    double x, y, z, qx, qy, qz, qw;
    std::string rest;
    if (!(fields >> g.scan >> x >> y >> z >> qx >> qy >> qz >> qw) || (fields >> rest) ||
        g.scan < 0) {
      throw InputError(path.string() + ":" + std::to_string(number) +
                       ": expected scan,x,y,z,qx,qy,qz,qw with scan >= 0");
    }
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (!std::isfinite(x + y + z) || !(std::abs(q.norm() - 1.0) < 1e-3)) {
      throw InputError(path.string() + ":" + std::to_string(number) +
                       ": non-finite position or a quaternion that is not unit");
    }
    g.T_world_base.linear() = q.normalized().toRotationMatrix();
    g.T_world_base.translation() = Eigen::Vector3d(x, y, z);
    out.push_back(g);
  }
  return out;
}

std::string scan_stem(int scan) {
  char name[32];
  std::snprintf(name, sizeof name, "scan_%03d", scan);
  return name;
}

fs::path ScanSet::pcap(const GroundTruthScan& g) const {
  return dir / (scan_stem(g.scan) + ".pcap");
}

fs::path ScanSet::mount(const GroundTruthScan& g) const {
  // A scan's own mount file (pole: the height varies per scan), else the set's.
  const fs::path own = dir / (scan_stem(g.scan) + ".mount.yaml");
  return fs::is_regular_file(own) ? own : dir / "mount.yaml";
}

ScanSet read_scan_set(const std::string& dir, const std::string& option) {
  ScanSet set;
  set.dir = fs::path(dir);
  set.name = set.dir.filename().empty() ? set.dir.parent_path().filename().string()
                                        : set.dir.filename().string();
  require_file(set.dir / "ground_truth.csv", option);
  set.scans = read_ground_truth(set.dir / "ground_truth.csv");
  if (set.scans.empty()) {
    throw InputError(option + " " + dir + ": ground_truth.csv lists no scan (empty set)");
  }
  for (const auto& g : set.scans) {
    require_file(set.pcap(g), option + " " + dir);
    if (!fs::is_regular_file(set.dir / (scan_stem(g.scan) + ".mount.yaml"))) {
      require_file(set.dir / "mount.yaml",
                   option + " " + dir + " (no " + scan_stem(g.scan) + ".mount.yaml either)");
    }
  }
  return set;
}

MapDrive cut_map_drive(const fs::path& pcap, const calib::MountModel& mount,
                       const calib::Trajectory& trajectory, const calib::IntensityLut* lut,
                       const localizer::PlaceCutConfig& config) {
  std::vector<localizer::StampedPose> poses;
  poses.reserve(trajectory.poses().size());
  for (const auto& p : trajectory.poses()) poses.push_back({p.t_ns, p.T_world_base});
  localizer::PlaceCutter cutter(std::move(poses), config);
  pipeline::AssemblyConfig drive_config;
  drive_config.rotations = 0;
  std::vector<float> raw, cal;
  MapDrive out;
  out.mount = mount;
  const pipeline::AssemblyReport report = pipeline::assemble_stream(
      pcap, mount, &trajectory, drive_config, [&](const pipeline::AssembledCloud& chunk) {
        const auto& p = chunk.points;
        // The chunk's own points: its arrays have the chunk's capacity, and past its size (the
        // last chunk of a drive is partly filled) they still hold the previous chunk's points.
        const std::size_t n = chunk.size();
        raw.resize(n);
        cal.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
          raw[i] = static_cast<float>(p.intensity_raw[i]);
          cal[i] = calibrated_intensity(lut, p.ring[i], p.intensity_raw[i]);
        }
        const auto first = [n](const auto& v) { return std::span(v.data(), n); };
        cutter.add({first(p.x), first(p.y), first(p.z), raw, cal, first(p.t_ns)});
        // Bounded memory: places whose window closed a second before this chunk are compacted.
        if (n > 0) {
          cutter.flush_until(*std::min_element(p.t_ns.begin(), p.t_ns.begin() + n) -
                             platform::kNsPerS);
        }
      });
  out.points = report.points_out;
  out.cut_stats = cutter.stats();
  out.places = cutter.finish();
  return out;
}

ScanCloud read_scan(const ScanSource& source, const calib::IntensityLut* lut) {
  if (source.recording.empty() == source.cloud.empty()) {
    throw InputError("give either " + source.recording_option + " or --cloud FILE");
  }
  if (!source.recording.empty()) {
    require_file(source.recording, source.recording_option);
    const calib::MountModel mount =
        config::read_mount_yaml(scan_mount_path(source.recording, source.mount));
    return assemble_scan_cloud(source.recording, mount, lut);
  }
  require_file(source.cloud, "--cloud");
  if (lut != nullptr) {
    throw InputError("--intensity applies to recordings (per-beam LUT), not --cloud");
  }
  ScanCloud scan;
  scan.cloud = read_cloud(source.cloud, parse_cloud_format(source.cloud_format));
  return scan;  // a cloud file is in its sensor's frame: the viewpoint stays at the origin
}

ScanCloud assemble_scan_cloud(const fs::path& pcap, const calib::MountModel& mount,
                              const calib::IntensityLut* lut) {
  pipeline::Scan scan = pipeline::assemble_scan(pcap, mount, nullptr, pipeline::AssemblyConfig{});
  ScanCloud out;
  out.report = std::move(scan.report);
  out.cloud.reserve(scan.cloud.size());
  out.intensity_calibrated.reserve(lut != nullptr ? scan.cloud.size() : 0);
  to_localizer_input(scan.cloud, lut, out.cloud, out.intensity_calibrated);
  out.viewpoint = mount.T_base_mount.translation().cast<float>();
  return out;
}

}  // namespace ishot::workflow
