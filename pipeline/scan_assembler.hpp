#pragma once
// Encoder-synced scan assembly and deskew (docs/assembly.md). Reads one recording (LiDAR
// data + encoder datagrams in one pcap), gives every point the mount angle interpolated at its
// own time and, with a trajectory, the vehicle pose at its own time:
//   p_base  = T_base_mount * R(motor_axis, theta(t)) * T_mount_lidar * p_lidar
//   p_world = T_world_base(t + lidar_to_trajectory_offset_ns) * p_base
// t = the point's decoded LiDAR time (column time + laser firing offset, host clock, ns); encoder
// sample times are put on that time line by MountModel::encoder_to_lidar_offset_ns.
// Two modes: a static scan of `rotations` full mount turns cut on the encoder angle, or a drive
// (rotations = 0) streamed in chunks with bounded memory. Missing data (encoder gap, lost LiDAR
// packets, stopped motor, short recording, trajectory not covering) is never silently stitched:
// it is reported in AssemblyReport::issues with times and counts.
// Setup errors (files, config) throw AssemblyError or the readers' own typed errors.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "calib/mount_model.hpp"
#include "calib/trajectory.hpp"
#include "driver/decode/encoder_track.hpp"
#include "driver/decode/point_cloud.hpp"
#include "platform/clock.hpp"

namespace ishot::pipeline {

class AssemblyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct AssemblyConfig {
  // Static scan: full mount turns per scan, cut on the encoder angle (the paper uses 2).
  // 0 = drive mode: every point of [start_ns, end_ns) of the recording, no cut.
  int rotations = 2;
  // Range filters (paper, section on descriptors / intensity calibration), from the LiDAR origin.
  double min_range_m = 0.0;             // closer returns dropped (0: keep all)
  double max_range_m = 40.0;            // farther returns dropped: not used for description
  double intensity_max_range_m = 30.0;  // farther: point kept, kPointIntensityTrusted not set
  // Drive mode window on the LiDAR time line [ns]; scan mode starts at start_ns too.
  int64_t start_ns = std::numeric_limits<int64_t>::min();
  int64_t end_ns = std::numeric_limits<int64_t>::max();
  // Trajectory time = LiDAR time + this (0 when poses are stamped on the decoded LiDAR clock).
  int64_t lidar_to_trajectory_offset_ns = 0;
  // Points at most this far outside the trajectory's time range take its first / last pose
  // (the decoded LiDAR clock runs ~1.5 ms behind true firing time: docs/sim-sensor.md "Clocks");
  // farther out they are dropped and reported. 10 ms is 3 cm at 3 m/s.
  int64_t trajectory_margin_ns = 10 * platform::kNsPerMs;
  // Encoder: spacing longer than this is a gap (no interpolation across it); motor "stopped"
  // below stopped_speed_rad_per_s mean over stopped_window_ns.
  int64_t max_encoder_gap_ns = 20 * platform::kNsPerMs;
  double stopped_speed_rad_per_s = 0.1;
  int64_t stopped_window_ns = 200 * platform::kNsPerMs;
  // Streaming: a decoded packet waits for encoder samples after its last point at most this long
  // (record time) before it is placed with what is there.
  int64_t encoder_wait_ns = 100 * platform::kNsPerMs;
  std::size_t chunk_points = 1 << 16;  // points per callback in drive mode (>= 1)
  std::size_t max_issues = 256;        // issues kept in the report; more are only counted
  uint16_t lidar_port = 2368;
  uint16_t encoder_port = 2370;
};

// AssembledCloud::flags bits.
enum PointFlag : uint8_t {
  kPointIntensityTrusted = 1,  // range <= intensity_max_range_m: usable for intensity calibration
};

// Assembled points, structure of arrays with a capacity fixed at construction. `points` holds
// x y z in the output frame (base, or world with a trajectory) [m], intensity_raw, ring,
// azimuth_cdeg (the LiDAR's own azimuth), t_ns (LiDAR time line) and return_flags; range_m and
// flags run parallel to it. push() never allocates.
class AssembledCloud {
 public:
  explicit AssembledCloud(std::size_t capacity);
  [[nodiscard]] std::size_t size() const noexcept { return points.size(); }
  [[nodiscard]] std::size_t capacity() const noexcept { return points.capacity(); }
  void clear() noexcept { points.clear(); }
  // Appends one point (index i of `from`) placed at (x, y, z); false when full.
  bool push(const driver::PointCloud& from, std::size_t i, float x, float y, float z, float range,
            uint8_t flag_bits) noexcept;
  [[nodiscard]] bool intensity_trusted(std::size_t i) const noexcept {
    return (flags[i] & kPointIntensityTrusted) != 0;
  }

  driver::PointCloud points;
  std::vector<float> range_m;  // from the LiDAR origin
  std::vector<uint8_t> flags;  // PointFlag
};

enum class IssueKind : uint8_t {
  kEncoderGap,             // no encoder samples for longer than max_encoder_gap_ns
  kLidarGap,               // data packets lost (top-of-hour sequence)
  kMotorStopped,           // mount speed below stopped_speed_rad_per_s
  kIncomplete,             // recording ended before `rotations` turns were covered
  kNoEncoder,              // no usable encoder sample at all
  kTrajectoryNotCovering,  // points whose time the trajectory does not cover (dropped)
};
[[nodiscard]] const char* to_string(IssueKind kind) noexcept;

struct ScanIssue {
  IssueKind kind = IssueKind::kEncoderGap;
  int64_t start_ns = 0;  // LiDAR time line
  int64_t end_ns = 0;
  uint64_t missing = 0;  // encoder samples / LiDAR packets missing, points dropped
  double detail = 0.0;   // kIncomplete: turns covered; kMotorStopped: lowest mean speed [rad/s]
  [[nodiscard]] std::string describe() const;  // one line with times (s) and counts
};

struct AssemblyReport {
  int64_t start_ns = 0;  // first assembled point (scan start: first point with a mount angle)
  int64_t end_ns = 0;    // last assembled point
  // Mount turns of the window: N for a complete scan (cut at exactly N * 2 pi), else
  // |theta(last point) - theta(start)| / 2 pi.
  double rotations_covered = 0.0;
  bool complete = false;  // scan mode: the N turns were reached (drive mode: true)
  uint64_t lidar_packets = 0;
  uint64_t encoder_samples = 0;
  uint64_t points_decoded = 0;
  uint64_t points_out = 0;
  uint64_t dropped_range = 0;            // outside [min_range_m, max_range_m]
  uint64_t dropped_no_angle = 0;         // inside the scan, but in an encoder gap / no sample after
  uint64_t dropped_trajectory = 0;       // outside the trajectory's time range
  uint64_t outside_window = 0;           // before the scan start / after its end or the window
  uint64_t dropped_capacity = 0;         // continuous assembly: beyond the scan buffer
  uint64_t lost_lidar_packets = 0;       // inside the window
  uint64_t missing_encoder_samples = 0;  // inside the window (sequence numbers skipped)
  uint64_t issues_not_kept = 0;          // beyond max_issues
  std::vector<ScanIssue> issues;         // in time order per kind
  [[nodiscard]] bool ok() const noexcept { return issues.empty() && issues_not_kept == 0; }
  [[nodiscard]] std::string summary() const;  // multi-line, for tools
};

// Drive mode output: `chunk` is reused after the call returns.
using ChunkCallback = std::function<void(const AssembledCloud& chunk)>;

// Streams the recording (config.rotations must be 0, or it stops after the N turns) through
// on_chunk. Memory is bounded by chunk_points and the encoder ring, whatever the recording's
// length. With a trajectory (may be null: base frame), points outside its time range are dropped
// and counted (kTrajectoryNotCovering); a trajectory that covers none of the recording throws
// AssemblyError. The per-point path does not allocate after the first chunk.
AssemblyReport assemble_stream(const std::filesystem::path& pcap, const calib::MountModel& mount,
                               const calib::Trajectory* trajectory, const AssemblyConfig& config,
                               const ChunkCallback& on_chunk);

struct Scan {
  AssembledCloud cloud{0};
  AssemblyReport report;
};

// One whole scan (scan mode, or a whole drive window if rotations = 0) in memory. Throws
// AssemblyError if a given trajectory does not cover the scan.
[[nodiscard]] Scan assemble_scan(const std::filesystem::path& pcap, const calib::MountModel& mount,
                                 const calib::Trajectory* trajectory, const AssemblyConfig& config);

// The encoder track the assembler uses for this mount: its offset, zero, direction; the gap and
// stopped thresholds of `config`. theta = zero_offset + direction * 2 pi * count / counts_per_rev.
[[nodiscard]] driver::EncoderTrackConfig encoder_track_config(const calib::MountModel& mount,
                                                              const AssemblyConfig& config);

// The scan cut on the mount angle: observe() the (unwrapped) angle of every point in time order.
// The first observed angle starts the scan (kBefore only before that); kInside while
// |theta - theta_start| < rotations * 2 pi; kDone from the first point at or beyond it on, for
// good. Noexcept, no allocation.
class RotationCutter {
 public:
  enum class State : uint8_t { kBefore, kInside, kDone };
  explicit RotationCutter(int rotations) noexcept : rotations_(rotations) {}
  State observe(double theta_rad) noexcept;
  [[nodiscard]] State state() const noexcept { return state_; }
  [[nodiscard]] double start_rad() const noexcept { return start_rad_; }
  [[nodiscard]] double last_inside_rad() const noexcept { return last_inside_rad_; }

 private:
  int rotations_;
  State state_ = State::kBefore;
  double start_rad_ = 0.0;
  double last_inside_rad_ = 0.0;
};

}  // namespace ishot::pipeline
