#pragma once
// Options shared by the subcommands that replay a capture (info, decode): they fill a
// CaptureReplayConfig. Validation happens in CLI11 (ranges, choices) and in to_config().
#include <CLI/CLI.hpp>

#include <string>

#include "driver/io/capture_replay.hpp"

namespace ishot::tools {

struct ReplayOptions {
  std::string capture;
  std::string calibration;
  std::string model;
  std::string interpolation = "adjacent";
  uint16_t lidar_port = driver::kDefaultLidarPort;
  uint16_t position_port = driver::kDefaultPositionPort;
  uint16_t encoder_port = driver::kDefaultEncoderPort;
  float min_range_m = 0.0f;
  float max_range_m = 1e9f;

  void add_to(CLI::App& command);
  [[nodiscard]] driver::CaptureReplayConfig to_config() const;
};

}  // namespace ishot::tools
