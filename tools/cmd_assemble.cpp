// ishot assemble: one deskewed cloud from a recording of the spinning mount (docs/assembly.md).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "calib/trajectory.hpp"
#include "config/mount_yaml.hpp"
#include "driver/io/cloud_writer.hpp"
#include "pipeline/scan_assembler.hpp"
#include "platform/clock.hpp"
#include "tools/commands.hpp"

namespace ishot::tools {

void add_assemble_command(CLI::App& app) {
  struct Options {
    std::string recording;
    std::string mount;
    std::string trajectory;
    std::optional<int> rotations;
    int64_t trajectory_offset_ns = 0;
    double max_range_m = pipeline::AssemblyConfig{}.max_range_m;
    double min_range_m = 0.0;
    bool allow_gaps = false;
    std::string out;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "assemble",
      "Assemble a scan from a recording of the spinning mount: every point gets the mount angle "
      "at its own time from the encoder (and, with --trajectory, the vehicle pose at its time), "
      "p = T_world_base(t) * T_base_mount * R(axis, theta(t)) * T_mount_lidar * p_lidar. "
      "Output frame: the world with --trajectory, else the vehicle base (x forward, y left, z up, "
      "m). A scan with an encoder gap, lost LiDAR packets, a stopped motor or fewer turns than "
      "asked is refused unless --allow-gaps");
  cmd->add_option("recording", o->recording, "Recording (pcap with LiDAR and encoder datagrams)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--mount", o->mount,
                  "Mount YAML (ishot-mount); default: mount.yaml next to the recording")
      ->check(CLI::ExistingFile);
  cmd->add_option("--trajectory", o->trajectory,
                  "TUM trajectory of T_world_base (t x y z qx qy qz qw, t in s on the LiDAR "
                  "clock): deskew into the world frame")
      ->check(CLI::ExistingFile);
  cmd->add_option("--trajectory-offset-ns", o->trajectory_offset_ns,
                  "Trajectory time = LiDAR point time + this [ns]; points more than 10 ms "
                  "outside the trajectory are dropped and reported")
      ->capture_default_str();
  cmd->add_option("--rotations", o->rotations,
                  "Full mount turns per scan, cut on the encoder angle from the first point with "
                  "a mount angle; 0 = the whole recording (a drive). Default 2, or 0 with "
                  "--trajectory")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-range-m", o->max_range_m,
                  "Drop points farther than this from the LiDAR [m] (paper: 40)")
      ->capture_default_str();
  cmd->add_option("--min-range-m", o->min_range_m, "Drop points closer than this [m]")
      ->capture_default_str();
  cmd->add_flag("--allow-gaps", o->allow_gaps,
                "Write the cloud even if the scan is flagged (gaps, stopped motor, incomplete); "
                "the issues are printed as warnings");
  cmd->add_option("--out", o->out,
                  "Output cloud, format from the extension: .pcd (binary, fields x y z intensity "
                  "ring azimuth_cdeg t_ns return) or .ply (t in s)")
      ->required();
  cmd->callback([o] {
    const std::filesystem::path recording(o->recording);
    const std::filesystem::path out(o->out);
    const auto format = driver::parse_cloud_format(
        out.extension().string().substr(out.extension().empty() ? 0 : 1));
    if (!format || *format == driver::CloudFormat::kCsv) {
      throw std::runtime_error("--out " + out.string() +
                               ": the extension must be .pcd or .ply (it decides the format)");
    }
    std::filesystem::path mount_path(o->mount);
    if (o->mount.empty()) {
      mount_path = recording.parent_path() / "mount.yaml";
      if (!std::filesystem::exists(mount_path)) {
        throw std::runtime_error("no --mount given and no mount.yaml next to the recording (" +
                                 mount_path.string() + "): pass --mount FILE");
      }
    }
    const calib::MountModel mount = config::read_mount_yaml(mount_path);
    std::optional<calib::Trajectory> trajectory;
    if (!o->trajectory.empty()) trajectory = calib::read_tum(o->trajectory);

    pipeline::AssemblyConfig config;
    config.rotations = o->rotations.value_or(trajectory ? 0 : 2);
    config.max_range_m = o->max_range_m;
    config.min_range_m = o->min_range_m;
    config.lidar_to_trajectory_offset_ns = o->trajectory_offset_ns;

    // Written to a side file first: a refused scan leaves no output behind.
    const std::filesystem::path partial = out.string() + ".partial";
    const int64_t started_ns = platform::monotonic_ns();
    pipeline::AssemblyReport report;
    {
      driver::CloudFileWriter writer(partial, *format);
      report = pipeline::assemble_stream(
          recording, mount, trajectory ? &*trajectory : nullptr, config,
          [&](const pipeline::AssembledCloud& chunk) { writer.append(chunk.points); });
      writer.finish();
    }
    const double wall_s = static_cast<double>(platform::monotonic_ns() - started_ns) * 1e-9;
    std::printf("%s", report.summary().c_str());
    if (!report.ok() && !o->allow_gaps) {
      std::filesystem::remove(partial);
      throw std::runtime_error(
          "the scan is flagged (" + std::to_string(report.issues.size() + report.issues_not_kept) +
          " issues above); nothing written. Pass --allow-gaps to write it anyway");
    }
    if (report.points_out == 0) {
      std::filesystem::remove(partial);
      throw std::runtime_error("no points assembled; nothing written");
    }
    std::filesystem::rename(partial, out);
    if (!report.ok()) {
      std::fprintf(stderr, "warning: wrote a flagged scan (--allow-gaps): %zu issues\n",
                   report.issues.size());
    }
    std::printf("wrote %llu points to %s (%s frame) in %.2f s (%.2f M points/s)\n",
                static_cast<unsigned long long>(report.points_out), out.string().c_str(),
                trajectory ? "world" : "base", wall_s,
                static_cast<double>(report.points_decoded) / wall_s * 1e-6);
  });
}

}  // namespace ishot::tools
