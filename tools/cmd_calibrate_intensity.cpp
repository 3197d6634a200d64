// ishot calibrate-intensity: unsupervised per-beam intensity tables from a calibration drive
// (docs/intensity-calibration.md).
#include <cstdio>
#include <memory>
#include <string>

#include "calib/intensity_histogram.hpp"
#include "calib/trajectory.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "pipeline/intensity_drive.hpp"
#include "tools/commands.hpp"

namespace ishot::tools {

namespace {

const char* fallback_name(calib::BeamFallback f) {
  switch (f) {
    case calib::BeamFallback::kNone:
      return "learned";
    case calib::BeamFallback::kMeanOfOtherBeams:
      return "FALLBACK mean of other beams";
    case calib::BeamFallback::kIdentity:
      return "FALLBACK identity";
  }
  return "?";
}

}  // namespace

void add_calibrate_intensity_command(CLI::App& app) {
  struct Options {
    std::string recording, mount, trajectory, out;
    double cell_m = calib::IntensityCalibrationConfig{}.cell_size_m;
    std::size_t max_cells = calib::IntensityCalibrationConfig{}.max_cells;
    std::size_t max_entries = calib::IntensityCalibrationConfig{}.max_entries;
    bool quiet = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate-intensity",
      "Learn per-beam intensity lookup tables from a calibration drive (Levinson & Thrun EM); "
      "writes the LUT and the observed raw histogram beside it (NAME.observed.csv)");
  cmd->add_option("recording", o->recording, "Calibration drive (pcap with LiDAR + encoder)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--mount", o->mount, "Mount YAML")->required()->check(CLI::ExistingFile);
  cmd->add_option("--trajectory", o->trajectory, "T_world_base poses (TUM)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "Output intensity LUT (YAML)")->required();
  cmd->add_option("--cell-m", o->cell_m, "Voxel edge of a map cell [m]")
      ->check(CLI::Range(0.05, 5.0))
      ->default_val(o->cell_m);
  cmd->add_option("--max-cells", o->max_cells, "Memory bound: cells (about 40 B each)")
      ->check(CLI::PositiveNumber)
      ->default_val(o->max_cells);
  cmd->add_option("--max-entries", o->max_entries,
                  "Memory bound: distinct (cell, beam, raw) entries (12 B each)")
      ->check(CLI::PositiveNumber)
      ->default_val(o->max_entries);
  cmd->add_flag("--quiet", o->quiet, "No progress bar");
  cmd->callback([o] {
    const calib::MountModel mount = config::read_mount_yaml(o->mount);
    const calib::Trajectory trajectory = calib::read_tum(o->trajectory);
    calib::IntensityCalibrationConfig config;
    config.cell_size_m = o->cell_m;
    config.max_cells = o->max_cells;
    config.max_entries = o->max_entries;
    int shown = -1;
    const auto progress = [&](double f) {
      const int percent = static_cast<int>(f * 100.0);
      if (o->quiet || percent == shown) return;
      shown = percent;
      const int bar = percent * 40 / 100;
      std::fprintf(stderr, "\rassembling [%-40s] %3d%%", std::string(bar, '#').c_str(), percent);
      std::fflush(stderr);
    };
    const pipeline::DriveCalibration cal =
        pipeline::calibrate_drive(o->recording, mount, trajectory, config, progress);
    if (!o->quiet)
      std::fprintf(stderr, "\rassembling [%s] done, running EM\n", std::string(40, '#').c_str());

    const calib::IntensityCalibrationResult& r = cal.result;
    config::write_intensity_lut(o->out, r.lut);
    const auto hist_path = calib::observed_histogram_path(o->out);
    calib::write_observed_histogram(hist_path, r.observed);

    const auto& c = cal.counters;
    std::printf("points           %llu decoded, %llu assembled\n",
                static_cast<unsigned long long>(cal.assembly.points_decoded),
                static_cast<unsigned long long>(cal.assembly.points_out));
    std::printf(
        "observations     %llu offered, %llu stored, %llu beyond %.0f m or too close, %llu "
        "retro-reflective (raw > 100), %llu dropped by the memory bounds\n",
        static_cast<unsigned long long>(c.observations_added),
        static_cast<unsigned long long>(c.accepted),
        static_cast<unsigned long long>(c.rejected_range), config.intensity_max_range_m,
        static_cast<unsigned long long>(c.retro_reflective),
        static_cast<unsigned long long>(c.dropped_cell_limit + c.dropped_entry_limit));
    std::printf("cells            %zu of %.2f m (%zu seen by >= %d beams, used)\n", cal.cells,
                config.cell_size_m, r.cells_used, config.min_beams_per_cell);
    std::printf("EM               %d iterations, %s, log-likelihood %.5f nats/observation\n",
                r.iterations, r.converged ? "converged" : "NOT converged",
                r.loglik_per_obs.empty() ? 0.0 : r.loglik_per_obs.back());
    for (int b = 0; b < calib::kCalibrationBeams; ++b) {
      const auto& br = r.beams[b];
      std::printf("beam %2d          %9llu observations, %3d raw values observed, %3d filled, %s\n",
                  b, static_cast<unsigned long long>(br.observations), br.raw_values_observed,
                  br.raw_values_filled, fallback_name(br.fallback));
    }
    for (const std::string& w : cal.warnings) std::printf("warning          %s\n", w.c_str());
    std::printf("wrote            %s, %s\n", o->out.c_str(), hist_path.string().c_str());
  });
}

}  // namespace ishot::tools
