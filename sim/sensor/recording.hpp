#pragma once
// One simulated recording: exactly the pcap `ishot record` would have captured from a VLP-16 on
// the spinning mount (docs/sim-sensor.md "Recording layout"): LiDAR data packets and position
// packets from 192.168.1.201 (ports 2368 / 8308, broadcast), encoder datagrams from
// 192.168.1.100 (port 2370), in host receive order, record time = send time + network latency;
// with NetworkConfig's loss and reordering, some data packets missing or late.
// Same config and seed -> byte-identical file. Setup errors throw (PcapError, TrajectoryError,
// std::invalid_argument); the call is single-threaded and allocates only at setup.
#include <cstdint>
#include <filesystem>

#include "calib/mount_model.hpp"
#include "calib/trajectory.hpp"
#include "sim/sensor/lidar.hpp"
#include "sim/sensor/mount.hpp"
#include "sim/world/scene.hpp"

namespace ishot::sim {

using calib::MountModel;
using calib::TimedPose;
using calib::Trajectory;
using calib::TrajectoryError;

struct NetworkConfig {
  uint32_t lidar_ip = 0xC0A801C9;    // 192.168.1.201, the VLP-16 factory address
  uint32_t encoder_ip = 0xC0A80164;  // 192.168.1.100
  uint32_t destination_ip = 0xFFFFFFFF;
  uint16_t lidar_port = 2368;
  uint16_t position_port = 8308;
  uint16_t encoder_port = 2370;
  int64_t latency_ns = 150'000;           // send -> host receive stamp
  int64_t latency_jitter_sd_ns = 20'000;  // Gaussian, clamped to >= latency/2
  int64_t min_spacing_ns = 10'000;        // one link: frames arrive in order, this far apart
  // A real network now and then loses a LiDAR data packet, or delivers one after the next
  // (ours: 0 / 0; about 0.1 % each on a loaded vehicle network). Each data packet is lost with
  // the first probability; a packet not lost is held back with the second and received right
  // after the next data packet (its own sensor timestamp kept).
  double data_loss_probability = 0.0;
  double data_reorder_probability = 0.0;
};

struct GpsConfig {
  bool enabled = false;  // true: $GPRMC in position packets, PPS locked, sensor clock = UTC
  double latitude_deg = -27.5292;  // CSIRO QCAT, Pullenvale (the paper's site)
  double longitude_deg = 152.9697;
};

struct RecordingConfig {
  uint64_t seed = 1;  // noise, dropouts, latency, encoder jitter, position packet spacing
  SimLidarConfig lidar;
  MountConfig mount;
  NetworkConfig network;
  GpsConfig gps;
  bool encoder = true;  // write encoder datagrams
  // Position packets: spacing drawn uniformly from this range; fitted to the VeloView VLP-16
  // capture (367 per 1902 data packets: mean 6.87 ms, observed 1.3..13.8 ms).
  double position_interval_min_ms = 1.3;
  double position_interval_max_ms = 12.4;
};

struct RecordingSummary {
  uint64_t lidar_packets = 0;
  uint64_t position_packets = 0;
  uint64_t encoder_packets = 0;
  uint64_t lost_data_packets = 0;       // not written (NetworkConfig::data_loss_probability)
  uint64_t reordered_data_packets = 0;  // written after the next data packet
  int64_t first_firing_ns = 0;          // host time of the first data packet's first firing
  int64_t first_lidar_record_ns = 0;    // its pcap record time
  // What host-aligned decoding (driver TimeBase, docs/time.md) adds to true firing times:
  // decoded t_ns = true firing time + lidar_time_bias_ns.
  [[nodiscard]] int64_t lidar_time_bias_ns() const noexcept {
    return first_lidar_record_ns - first_firing_ns;
  }
  // The truth for mount.yaml; its encoder_to_lidar_offset_ns = bias - encoder clock offset, so
  // that encoder t_ns + offset lands on the decoded LiDAR time line.
  MountModel mount;
};

// T_world_lidar(t) = T_world_base(t) * T_base_mount * Rz(theta(t)) * T_mount_lidar. The
// trajectory must cover [t_start_ns, t_start_ns + duration_ns] (or be constant).
[[nodiscard]] RecordingSummary write_recording(const Scene& scene, const RecordingConfig& config,
                                               const Trajectory& trajectory, int64_t t_start_ns,
                                               int64_t duration_ns,
                                               const std::filesystem::path& pcap);

}  // namespace ishot::sim
