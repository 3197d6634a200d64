#pragma once
// Calibration drive -> intensity observations -> calib::IntensityCalibrator: the
// pipeline stage between assemble_stream (drive mode, world frame with the trajectory) and the
// EM in calib/. Used by `ishot calibrate-intensity`. Setup errors (files, a trajectory covering
// none of the recording) throw the readers' / AssemblyError; data problems come back as warnings.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "calib/intensity_calibration.hpp"
#include "pipeline/scan_assembler.hpp"

namespace ishot::pipeline {

struct DriveCalibration {
  calib::IntensityCalibrationResult result;
  calib::IntensityCalibrationCounters counters;
  AssemblyReport assembly;
  std::size_t cells = 0;
  std::vector<std::string> warnings;  // assembly issues first, then the calibration's
};

// `progress` gets the fraction (0..1) of the trajectory's time span processed so far.
DriveCalibration calibrate_drive(const std::filesystem::path& pcap, const calib::MountModel& mount,
                                 const calib::Trajectory& trajectory,
                                 const calib::IntensityCalibrationConfig& config,
                                 const std::function<void(double)>& progress = {});

}  // namespace ishot::pipeline
