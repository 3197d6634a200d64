#pragma once
// Inputs shared by the map and evaluation subcommands (eval-descriptors, build-map, fit-model,
// localize, eval-localization): a scan set's ground truth, the mapping drive assembled in the
// world frame and cut into places (paper Sec. III-B), and a static scan assembled in its base
// frame, both with raw and (given a LUT) calibrated intensity. Setup errors throw InputError
// (the commands map it to exit code 2) or the readers' own typed errors.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "calib/intensity_lut.hpp"
#include "calib/mount_model.hpp"
#include "calib/trajectory.hpp"
#include "localizer/features/cloud.hpp"
#include "localizer/places/place_cut.hpp"
#include "pipeline/scan_assembler.hpp"
#include "workflow/scan_input.hpp"

namespace ishot::workflow {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void require_file(const std::filesystem::path& path, const std::string& what);

struct GroundTruthScan {
  int scan = 0;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
};
// ground_truth.csv of a scan set (docs/simulator.md): header scan,x,y,z,qx,qy,qz,qw, one row per
// scan, T_world_base. Strict: a malformed row names the file and line.
[[nodiscard]] std::vector<GroundTruthScan> read_ground_truth(const std::filesystem::path& path);
[[nodiscard]] std::string scan_stem(int scan);  // "scan_007"

// A scan set folder: scan_NNN.pcap + ground_truth.csv + scan_NNN.mount.yaml or mount.yaml.
struct ScanSet {
  std::string name;  // the folder's name (result key)
  std::filesystem::path dir;
  std::vector<GroundTruthScan> scans;
  [[nodiscard]] std::filesystem::path pcap(const GroundTruthScan& g) const;
  [[nodiscard]] std::filesystem::path mount(const GroundTruthScan& g) const;  // own, else set's
};
// Checks every file named by ground_truth.csv exists; `option` names the flag in messages.
[[nodiscard]] ScanSet read_scan_set(const std::string& dir, const std::string& option);

// The mapping drive (DIR/drive.pcap with DIR/mount.yaml, DIR/trajectory.tum unless given)
// assembled in the world frame, streamed into a PlaceCutter with bounded memory.
struct MapDrive {
  std::vector<localizer::Place> places;
  calib::MountModel mount;
  uint64_t points = 0;  // assembled points offered to the cutter
  localizer::PlaceCutStats cut_stats;
};
[[nodiscard]] MapDrive cut_map_drive(const std::filesystem::path& pcap,
                                     const calib::MountModel& mount,
                                     const calib::Trajectory& trajectory,
                                     const calib::IntensityLut* lut,
                                     const localizer::PlaceCutConfig& config);

// A static scan in its base frame: cloud.intensity = raw, `intensity_calibrated` parallel (empty
// without a LUT); viewpoint = the mount origin in the base frame (normals face it).
struct ScanCloud {
  localizer::Cloud cloud;
  std::vector<float> intensity_calibrated;
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();
  pipeline::AssemblyReport report;
};
// Where a static scan's mount YAML is by default: SCAN.mount.yaml beside the scan when it
// exists, else the folder's mount.yaml (not checked).
[[nodiscard]] std::filesystem::path default_scan_mount(const std::filesystem::path& scan);
// `given` when not empty, else default_scan_mount(scan); throws InputError when it is missing.
[[nodiscard]] std::filesystem::path scan_mount_path(const std::filesystem::path& scan,
                                                    const std::filesystem::path& given);

[[nodiscard]] ScanCloud assemble_scan_cloud(const std::filesystem::path& pcap,
                                            const calib::MountModel& mount,
                                            const calib::IntensityLut* lut);

// One scan to localize, either a recorded static scan (with its mount YAML, or else
// default_scan_mount) or a cloud file in its sensor's frame (viewpoint at the origin). `lut`
// calibrates a recording's intensity; with a cloud it is an InputError. Missing files are
// InputErrors naming `recording_option` or --cloud.
struct ScanSource {
  std::filesystem::path recording, mount;  // SCAN.pcap [--mount FILE], or ...
  std::filesystem::path cloud;             // ... --cloud FILE
  std::string cloud_format = "kitti";      // kitti, pcd or ply
  std::string recording_option = "SCAN";
};
[[nodiscard]] ScanCloud read_scan(const ScanSource& source, const calib::IntensityLut* lut);

}  // namespace ishot::workflow
