#pragma once
// vehicle.yaml (docs/vehicle.example.yaml) -> VehicleConfig, the on-vehicle runtime's settings.
//   format: ishot-vehicle
//   version: 1
//   map: {db, mount, model, intensity}             db and mount required
//   sensor: {bind_address, lidar_port, encoder_port, model, calibration, receive_buffer_bytes}
//   capacities: {packets_in_flight, points_per_scan, max_keypoints, results_in_flight}
//   threads: {receive, assemble, localize: {name, cpu, fifo_priority}, workers,
//             first_worker_cpu, lock_memory}
//   outputs: {json_stdout, pose_file, udp, health_period_s}
//   localize: {seed, xi, max_candidates, rotations, max_range_m, dense_residual_m2}
//   warmup_scans
// Every other key is optional and keeps the struct's default. Strict: unknown keys anywhere and
// wrong value types are refused naming the key path; the result is validate()d. Every failure
// throws VehicleConfigError "<source>: <key path> ...". Setup-time only.
#include <filesystem>
#include <string>

#include "config/vehicle_config.hpp"

namespace ishot::config {

inline constexpr int kVehicleYamlVersion = 1;

// `source` names the text in messages (a file name). Paths are kept as written.
[[nodiscard]] VehicleConfig parse_vehicle_yaml(const std::string& text, const std::string& source);
// Reads the file; relative paths in map:, sensor.calibration and outputs.pose_file are resolved
// against the file's folder (made absolute), so the config works from any working directory.
[[nodiscard]] VehicleConfig read_vehicle_yaml(const std::filesystem::path& path);

}  // namespace ishot::config
