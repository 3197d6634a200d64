#include "pipeline/scan_builder.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace ishot::pipeline {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
// Decoded packets waiting for the encoder samples that bracket their points. At 754 packets/s
// (single return) this is 170 ms, longer than encoder_wait_ns by default.
constexpr std::size_t kPendingPackets = 128;

double seconds(int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }

// Stable by start time, in place: std::stable_sort would take a buffer from the heap.
void sort_by_start(std::vector<ScanIssue>& issues) noexcept {
  for (std::size_t i = 1; i < issues.size(); ++i) {
    const ScanIssue moving = issues[i];
    std::size_t j = i;
    for (; j > 0 && moving.start_ns < issues[j - 1].start_ns; --j) issues[j] = issues[j - 1];
    issues[j] = moving;
  }
}

}  // namespace

const char* to_string(ScanEnd end) noexcept {
  switch (end) {
    case ScanEnd::kComplete:
      return "complete";
    case ScanEnd::kBroken:
      return "broken";
    case ScanEnd::kIncomplete:
      return "incomplete";
    case ScanEnd::kOverflow:
      return "overflow";
  }
  return "unknown";
}

ScanBuilder::ScanBuilder(const calib::MountModel& mount, const calib::Trajectory* trajectory,
                         const AssemblyConfig& config, std::size_t packet_points)
    : config_(config),
      trajectory_(trajectory),
      track_(encoder_track_config(mount, config)),
      cutter_(config.rotations),
      chunk_(0) {
  axis_ = mount.motor_axis.normalized();
  T_base_mount_ = mount.T_base_mount;
  T_mount_lidar_ = mount.T_mount_lidar;
  candidates_.reserve(config.max_issues);
  report_.issues.reserve(config.max_issues + 2);
  slots_.reserve(kPendingPackets);
  for (std::size_t i = 0; i < kPendingPackets; ++i) slots_.emplace_back(packet_points);
}

ScanBuilder::ScanBuilder(const calib::MountModel& mount, const calib::Trajectory* trajectory,
                         const AssemblyConfig& config, std::size_t packet_points,
                         const ChunkCallback& on_chunk)
    : ScanBuilder(mount, trajectory, config, packet_points) {
  on_chunk_ = &on_chunk;
  chunk_ = AssembledCloud(config.chunk_points);
}

ScanBuilder::ScanBuilder(const calib::MountModel& mount, const AssemblyConfig& config,
                         std::size_t packet_points, ScanSink& sink)
    : ScanBuilder(mount, nullptr, config, packet_points) {
  if (config.rotations < 1) {
    throw AssemblyError("continuous assembly needs rotations >= 1 (static scans)");
  }
  sink_ = &sink;
}

void ScanBuilder::on_event(const PacketEvent& e, const PacketPoints& points) noexcept {
  // Packets that waited long enough for their encoder samples are placed with what exists.
  while (pending_ > 0 && front().record_ns + config_.encoder_wait_ns < e.record_ns) place_front();
  if (e.gap) {
    remember({IssueKind::kLidarGap, e.gap_start_ns, e.gap_end_ns, e.gap_lost, false});
  }
  if (e.kind == PacketKind::kLidar) {
    ++report_.lidar_packets;
    if (pending_ == kPendingPackets) place_front();
    Slot& slot = slots_[(head_ + pending_) % kPendingPackets];
    slot.cloud.clear();
    const driver::PointCloud& from = points.cloud;
    for (std::size_t i = 0; i < from.size(); ++i) {
      (void)slot.cloud.push(from.x[i], from.y[i], from.z[i], from.intensity_raw[i], from.ring[i],
                            from.azimuth_cdeg[i], from.t_ns[i], from.return_flags[i]);
    }
    slot.record_ns = points.record_ns;
    slot.last_t_ns = points.last_t_ns;
    slot.clock_jump = e.clock_jump;
    ++pending_;
  } else if (e.kind == PacketKind::kEncoder) {
    push_encoder(e.sample);
    while (pending_ > 0 && front().last_t_ns <= track_.newest_ns()) place_front();
  }
}

AssemblyReport ScanBuilder::finish() {
  if (sink_ != nullptr) {
    draining_ = true;
    while (pending_ > 0) place_front();
    if (started_) end_scan(ScanEnd::kIncomplete);
    return {};
  }
  while (pending_ > 0 && !finished_) place_front();
  flush();
  finalize();
  if (trajectory_ != nullptr && report_.dropped_trajectory > 0 && report_.points_out == 0) {
    char text[200];
    std::snprintf(text, sizeof(text),
                  "the trajectory (%.3f .. %.3f s) covers none of the recording's points "
                  "(%.3f .. %.3f s on the LiDAR clock)",
                  seconds(trajectory_->start_ns()), seconds(trajectory_->end_ns()),
                  seconds(report_.start_ns), seconds(report_.end_ns));
    throw AssemblyError(text);
  }
  return report_;
}

void ScanBuilder::push_encoder(const driver::EncoderSample& sample) noexcept {
  const uint64_t gaps_before = track_.stats().gaps;
  const uint64_t missing_before = track_.stats().missing_sequences;
  const int64_t previous_ns = track_.newest_ns();
  const bool had_samples = !track_.empty();
  if (track_.push(sample) != driver::EncoderPush::kAccepted) return;
  ++report_.encoder_samples;
  const uint64_t missing = track_.stats().missing_sequences - missing_before;
  if (had_samples && (track_.stats().gaps > gaps_before || missing > 0)) {
    // A skip shorter than max_encoder_gap_ns is still interpolated (a few ms of a smooth turn);
    // it is counted, but only a real gap becomes an issue.
    remember({IssueKind::kEncoderGap, previous_ns, track_.newest_ns(), missing,
              track_.stats().gaps == gaps_before});
  }
}

void ScanBuilder::remember(const Candidate& c) noexcept {
  if (candidates_.size() < candidates_.capacity()) {
    candidates_.push_back(c);
  } else {
    ++report_.issues_not_kept;
  }
}

void ScanBuilder::place_front() noexcept {
  Slot& slot = front();
  if (slot.clock_jump && sink_ != nullptr && started_) end_scan(ScanEnd::kBroken);
  place(slot.cloud);
  head_ = (head_ + 1) % kPendingPackets;
  --pending_;
}

void ScanBuilder::place(const driver::PointCloud& cloud) noexcept {
  for (std::size_t i = 0; i < cloud.size(); ++i) place_point(cloud, i);
  if (started_ && !finished_ && cloud.size() > 0) check_motor(cloud.t_ns[cloud.size() - 1]);
}

// The per-point path: angle, cut, range filter, mount chain, pose. No allocation.
void ScanBuilder::place_point(const driver::PointCloud& cloud, std::size_t i) noexcept {
  const bool scan_mode = config_.rotations > 0;
  const bool continuous = sink_ != nullptr;
  ++report_.points_decoded;
  const int64_t t = cloud.t_ns[i];
  if (!continuous) {
    if (finished_ || t < config_.start_ns) {
      ++report_.outside_window;
      return;
    }
    if (t >= config_.end_ns) {
      ++report_.outside_window;
      finished_ = true;
      return;
    }
  }
  const auto theta = track_.angle_at(t);
  if (!theta) {
    if (draining_ && t > track_.newest_ns()) {
      // The stream ended before the encoder sample that would bracket this point: the scan in
      // progress is cut short (incomplete), not broken by a gap.
      ++report_.outside_window;
    } else if (started_) {
      ++report_.dropped_no_angle;
      if (continuous) end_scan(ScanEnd::kBroken);  // a scan does not cross an encoder gap
    } else if (scan_mode) {
      ++report_.outside_window;  // the scan starts at the first point with an angle
    } else {
      ++report_.dropped_no_angle;
    }
    return;
  }
  if (scan_mode && cutter_.observe(*theta) == RotationCutter::State::kDone) {
    if (!continuous) {
      ++report_.outside_window;
      finished_ = true;
      report_.complete = true;
      return;
    }
    // The first point beyond the cut starts the next scan.
    end_scan(ScanEnd::kComplete);
    (void)cutter_.observe(*theta);
  }
  if (!started_) start_scan(t, *theta);
  report_.end_ns = t;
  theta_last_ = *theta;

  const Eigen::Vector3d p_lidar(cloud.x[i], cloud.y[i], cloud.z[i]);
  const double range = p_lidar.norm();
  if (range < config_.min_range_m || range > config_.max_range_m) {
    ++report_.dropped_range;
    return;
  }
  // R(axis, theta) by Rodrigues' formula: cheaper than building the matrix per point.
  const Eigen::Vector3d q = T_mount_lidar_ * p_lidar;
  const double c = std::cos(*theta);
  const double s = std::sin(*theta);
  const Eigen::Vector3d rotated = q * c + axis_.cross(q) * s + axis_ * (axis_.dot(q) * (1.0 - c));
  Eigen::Vector3d p = T_base_mount_ * rotated;
  if (trajectory_ != nullptr) {
    const int64_t t_traj = t + config_.lidar_to_trajectory_offset_ns;
    if (!trajectory_->is_constant() &&
        (t_traj < trajectory_->start_ns() - config_.trajectory_margin_ns ||
         t_traj > trajectory_->end_ns() + config_.trajectory_margin_ns)) {
      ++report_.dropped_trajectory;
      note_uncovered(t);
      return;
    }
    p = trajectory_->pose_at(t_traj) * p;
  }
  const uint8_t flags = range <= config_.intensity_max_range_m ? kPointIntensityTrusted : 0;
  AssembledCloud* out = continuous ? target_ : &chunk_;
  if (out == nullptr || !out->push(cloud, i, static_cast<float>(p.x()), static_cast<float>(p.y()),
                                   static_cast<float>(p.z()), static_cast<float>(range), flags)) {
    ++report_.dropped_capacity;  // continuous only: the chunk is flushed before it is full
    return;
  }
  ++report_.points_out;
  if (!continuous && chunk_.size() == chunk_.capacity()) flush();
}

void ScanBuilder::start_scan(int64_t t_ns, double theta) noexcept {
  started_ = true;
  report_.start_ns = t_ns;
  theta_start_ = theta;
  if (sink_ != nullptr) {
    target_ = sink_->acquire();
    if (target_ != nullptr) target_->clear();
  }
}

void ScanBuilder::end_scan(ScanEnd end) noexcept {
  report_.complete = end == ScanEnd::kComplete;
  finalize();
  if (end == ScanEnd::kComplete && report_.dropped_capacity > 0) end = ScanEnd::kOverflow;
  sink_->release(target_, report_, end);
  target_ = nullptr;
  // Gaps that ended before this scan's last point cannot touch the next scan.
  std::size_t kept = 0;
  for (const Candidate& c : candidates_) {
    if (c.end_ns >= report_.end_ns) candidates_[kept++] = c;
  }
  candidates_.resize(kept);
  report_.issues.clear();
  AssemblyReport fresh;
  fresh.issues.swap(report_.issues);  // keeps the reserved storage
  report_ = std::move(fresh);
  started_ = false;
  stopped_issue_ = nullptr;
  uncovered_issue_ = nullptr;
  cutter_ = RotationCutter(config_.rotations);
}

void ScanBuilder::check_motor(int64_t t_ns) noexcept {
  const auto stopped = track_.motor_stopped(t_ns);
  if (!stopped || !*stopped) return;
  const auto speed = track_.speed_rad_per_s(t_ns - config_.stopped_window_ns, t_ns);
  const double v = speed ? std::abs(*speed) : 0.0;
  if (stopped_issue_ && stopped_issue_->end_ns + 2 * config_.stopped_window_ns >= t_ns) {
    stopped_issue_->end_ns = t_ns;
    stopped_issue_->detail = std::min(stopped_issue_->detail, v);
    return;
  }
  stopped_issue_ = add_issue({IssueKind::kMotorStopped, t_ns, t_ns, 0, v});
}

void ScanBuilder::note_uncovered(int64_t t_ns) noexcept {
  if (uncovered_issue_ && uncovered_issue_->end_ns + platform::kNsPerS >= t_ns) {
    uncovered_issue_->end_ns = t_ns;
    ++uncovered_issue_->missing;
    return;
  }
  uncovered_issue_ = add_issue({IssueKind::kTrajectoryNotCovering, t_ns, t_ns, 1, 0.0});
}

// Pointer into report_.issues (reserved, never reallocates); null when the report is full.
ScanIssue* ScanBuilder::add_issue(const ScanIssue& issue) noexcept {
  if (report_.issues.size() >= config_.max_issues) {
    ++report_.issues_not_kept;
    return nullptr;
  }
  report_.issues.push_back(issue);
  return &report_.issues.back();
}

void ScanBuilder::flush() {
  if (chunk_.size() == 0) return;
  if (*on_chunk_) (*on_chunk_)(chunk_);
  chunk_.clear();
}

void ScanBuilder::finalize() noexcept {
  // A complete scan's window is exactly N turns of mount angle, even where its last points are
  // missing (the tilted LiDAR sees sky for part of every sensor rotation).
  report_.rotations_covered = report_.complete && config_.rotations > 0
                                  ? static_cast<double>(config_.rotations)
                              : started_ ? std::abs(theta_last_ - theta_start_) / kTwoPi
                                         : 0.0;
  if (config_.rotations == 0) report_.complete = true;
  const int64_t lo = report_.start_ns;
  const int64_t hi = report_.end_ns;
  for (const Candidate& c : candidates_) {
    if (!started_ || c.end_ns < lo || c.start_ns > hi) continue;
    if (c.kind == IssueKind::kLidarGap) report_.lost_lidar_packets += c.missing;
    if (c.kind == IssueKind::kEncoderGap) report_.missing_encoder_samples += c.missing;
    if (c.counted_only) continue;  // short skip: interpolated across, counted
    (void)add_issue({c.kind, c.start_ns, c.end_ns, c.missing, 0.0});
  }
  if (report_.encoder_samples == 0) {
    (void)add_issue({IssueKind::kNoEncoder, 0, 0, report_.points_decoded, 0.0});
  }
  if (config_.rotations > 0 && !report_.complete) {
    (void)add_issue(
        {IssueKind::kIncomplete, report_.start_ns, report_.end_ns, 0, report_.rotations_covered});
  }
  sort_by_start(report_.issues);
}

}  // namespace ishot::pipeline
