#include "tools/replay_options.hpp"

#include <stdexcept>

namespace ishot::tools {

void ReplayOptions::add_to(CLI::App& command) {
  command.add_option("capture", capture, "Capture file (pcap or pcapng) with LiDAR data packets")
      ->required()
      ->check(CLI::ExistingFile);
  command
      .add_option("--calibration", calibration,
                  "Laser calibration: VeloView/LidarView XML or ROS velodyne YAML "
                  "(default: the model's built-in table; the VLP-32C has none)")
      ->check(CLI::ExistingFile);
  command
      .add_option("--model", model,
                  "Override the sensor model (default: from the product byte, checked against "
                  "the packet period and calibration)")
      ->check(CLI::IsMember({"vlp16", "puck-lite", "puck-hires", "hdl32e", "vlp32c"}));
  command
      .add_option("--interpolation", interpolation,
                  "Azimuth interpolation between blocks: adjacent (default), veloview "
                  "(VeloView's packet median), ros (ROS velodyne driver / nebula)")
      ->check(CLI::IsMember({"adjacent", "veloview", "ros"}));
  command.add_option("--lidar-port", lidar_port, "UDP destination port of LiDAR data packets")
      ->default_val(lidar_port);
  command.add_option("--position-port", position_port, "UDP destination port of position packets")
      ->default_val(position_port);
  command.add_option("--encoder-port", encoder_port, "UDP destination port of encoder datagrams")
      ->default_val(encoder_port);
  command
      .add_option("--min-range-m", min_range_m,
                  "Drop returns closer than this [m] (default: keep all)")
      ->check(CLI::Range(0.0f, 1000.0f));
  command
      .add_option("--max-range-m", max_range_m,
                  "Drop returns farther than this [m] (default: keep all)")
      ->check(CLI::Range(0.0f, 1e9f));
}

driver::CaptureReplayConfig ReplayOptions::to_config() const {
  driver::CaptureReplayConfig config;
  config.lidar_port = lidar_port;
  config.position_port = position_port;
  config.encoder_port = encoder_port;
  if (!calibration.empty()) config.calibration = calibration;
  if (!model.empty()) config.model = driver::parse_sensor_model(model);
  if (interpolation == "veloview")
    config.interpolation = driver::AzimuthInterpolation::kPacketMedian;
  if (interpolation == "ros") config.interpolation = driver::AzimuthInterpolation::kRosDriver;
  if (min_range_m > max_range_m)
    throw std::invalid_argument("--min-range-m is above --max-range-m");
  config.points.min_range_m = min_range_m;
  config.points.max_range_m = max_range_m;
  return config;
}

}  // namespace ishot::tools
