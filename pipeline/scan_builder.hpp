#pragma once
// The assembly half (docs/assembly.md): PacketStage events in, scans out. Decoded packets wait
// (up to AssemblyConfig::encoder_wait_ns of record time) for the encoder samples that bracket
// their points; then every point gets its mount angle, the scan cut, the range filter, the mount
// chain and (drive mode) the vehicle pose.
// Two outputs:
//  - one-shot (the offline assembler): one scan or drive window, streamed in chunks through a
//    ChunkCallback; finished() once the scan is cut;
//  - continuous (the runtime, docs/runtime.md): static scans of `rotations` turns one after
//    another, each written into a buffer the ScanSink lends and handed back complete or
//    discarded. A scan is contiguous: a point without a mount angle (encoder gap or stall) or a
//    LiDAR clock jump inside it discards it, and the next scan starts at the next point with an
//    angle. Lost LiDAR packets do not discard a scan; its report counts them.
// Not thread-safe. on_event() is noexcept and, after construction, allocation-free (the chunk
// callback and the sink may do what they like).
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "driver/decode/encoder_track.hpp"
#include "pipeline/packet_stage.hpp"
#include "pipeline/scan_assembler.hpp"

namespace ishot::pipeline {

enum class ScanEnd : uint8_t {
  kComplete,    // `rotations` turns
  kBroken,      // a point without a mount angle or a clock jump inside the scan
  kIncomplete,  // the stream ended first
  kOverflow,    // more points than the buffer holds (the rest were counted in dropped_capacity)
};
[[nodiscard]] const char* to_string(ScanEnd end) noexcept;

class ScanSink {
 public:
  virtual ~ScanSink() = default;
  // A buffer for the scan that starts now (cleared by the builder), or nullptr: the scan's
  // points are then only counted (AssemblyReport::points_out, dropped_capacity).
  virtual AssembledCloud* acquire() noexcept = 0;
  // The scan is over; `cloud` (may be nullptr) goes back to the sink either way.
  virtual void release(AssembledCloud* cloud, const AssemblyReport& report,
                       ScanEnd end) noexcept = 0;
};

class ScanBuilder {
 public:
  // One-shot. `trajectory` may be null (base frame); config validated by the caller.
  ScanBuilder(const calib::MountModel& mount, const calib::Trajectory* trajectory,
              const AssemblyConfig& config, std::size_t packet_points,
              const ChunkCallback& on_chunk);
  // Continuous static scans (config.rotations >= 1, base frame).
  ScanBuilder(const calib::MountModel& mount, const AssemblyConfig& config,
              std::size_t packet_points, ScanSink& sink);

  void on_event(const PacketEvent& e, const PacketPoints& points) noexcept;
  // End of stream: the waiting packets are placed with what exists. One-shot: returns the
  // report (throws AssemblyError when a trajectory covers none of it). Continuous: the scan in
  // progress is released as kIncomplete; returns an empty report.
  AssemblyReport finish();
  [[nodiscard]] bool finished() const noexcept { return finished_; }  // one-shot: scan cut
  // The encoder stream so far (gaps, missing sequence numbers, rejected samples).
  [[nodiscard]] const driver::EncoderTrackStats& encoder_stats() const noexcept {
    return track_.stats();
  }

 private:
  struct Slot {
    explicit Slot(std::size_t capacity) : cloud(capacity) {}
    driver::PointCloud cloud;
    int64_t record_ns = 0;
    int64_t last_t_ns = 0;
    bool clock_jump = false;  // the sensor clock jumped just before this packet
  };
  struct Candidate {  // a gap seen while reading, kept until the scan window is known
    IssueKind kind;
    int64_t start_ns;
    int64_t end_ns;
    uint64_t missing;
    bool counted_only = false;  // an encoder skip shorter than a gap: counted, not an issue
  };

  ScanBuilder(const calib::MountModel& mount, const calib::Trajectory* trajectory,
              const AssemblyConfig& config, std::size_t packet_points);
  Slot& front() noexcept { return slots_[head_]; }
  void push_encoder(const driver::EncoderSample& sample) noexcept;
  void remember(const Candidate& c) noexcept;
  void place_front() noexcept;
  void place(const driver::PointCloud& cloud) noexcept;
  void place_point(const driver::PointCloud& cloud, std::size_t i) noexcept;
  void start_scan(int64_t t_ns, double theta) noexcept;
  void end_scan(ScanEnd end) noexcept;
  void check_motor(int64_t t_ns) noexcept;
  void note_uncovered(int64_t t_ns) noexcept;
  ScanIssue* add_issue(const ScanIssue& issue) noexcept;
  void flush();
  void finalize() noexcept;

  AssemblyConfig config_;
  const calib::Trajectory* trajectory_;
  const ChunkCallback* on_chunk_ = nullptr;  // one-shot
  ScanSink* sink_ = nullptr;                 // continuous
  driver::EncoderTrack track_;
  RotationCutter cutter_;
  AssembledCloud chunk_;              // one-shot output chunk
  AssembledCloud* target_ = nullptr;  // continuous: the sink's buffer of the current scan
  AssemblyReport report_;
  std::vector<Candidate> candidates_;
  std::vector<Slot> slots_;  // decoded packets waiting for the encoder, a ring
  std::size_t head_ = 0;
  std::size_t pending_ = 0;
  bool started_ = false;
  bool finished_ = false;
  bool draining_ = false;  // continuous: finish() places what is pending, the stream has ended
  double theta_start_ = 0.0;
  double theta_last_ = 0.0;
  ScanIssue* stopped_issue_ = nullptr;
  ScanIssue* uncovered_issue_ = nullptr;
  Eigen::Vector3d axis_ = Eigen::Vector3d::UnitZ();
  Eigen::Isometry3d T_base_mount_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_mount_lidar_ = Eigen::Isometry3d::Identity();
};

}  // namespace ishot::pipeline
