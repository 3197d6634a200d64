// ishot decode: one point cloud file per sensor rotation.
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "driver/io/cloud_writer.hpp"
#include "tools/commands.hpp"
#include "tools/replay_options.hpp"

namespace ishot::tools {

void add_decode_command(CLI::App& app) {
  struct Options {
    ReplayOptions replay;
    std::string out_dir;
    std::string format = "csv";
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "decode",
      "Decode a capture into one point cloud per sensor rotation, cut where the azimuth wraps "
      "(the partial first and last rotations are kept). Axes: x forward, y left, z up [m]");
  o->replay.add_to(*cmd);
  cmd->add_option("--out", o->out_dir,
                  "Folder for frame_NNNNNN.<format> files (created if missing; "
                  "without it nothing is written)");
  cmd->add_option("--format", o->format,
                  "csv (x,y,z,intensity,ring,azimuth_cdeg,t_ns,return), pcd or ply")
      ->check(CLI::IsMember({"csv", "pcd", "ply"}));
  cmd->add_flag("--json", o->json, "Print {\"frames\": N, \"points_per_frame\": [...]}");
  cmd->callback([o] {
    const driver::CloudFormat format = *driver::parse_cloud_format(o->format);
    const std::filesystem::path out(o->out_dir);
    if (!o->out_dir.empty()) std::filesystem::create_directories(out);
    driver::CaptureReplay replay(o->replay.capture, o->replay.to_config());
    const driver::CaptureSummary s = replay.run([&](uint64_t index,
                                                    const driver::PointCloud& cloud) {
      if (o->out_dir.empty()) return;
      char name[64];
      std::snprintf(name, sizeof(name), "frame_%06llu.%s", static_cast<unsigned long long>(index),
                    std::string(driver::extension(format)).c_str());
      driver::write_cloud(out / name, cloud, format);
    });
    if (o->json) {
      const nlohmann::ordered_json j{{"frames", s.frames},
                                     {"points_per_frame", s.points_per_frame}};
      std::puts(j.dump().c_str());
    } else {
      uint64_t points = 0;
      for (const uint64_t n : s.points_per_frame) points += n;
      std::printf("decoded %llu frames, %llu points (%s, %s)%s%s\n",
                  static_cast<unsigned long long>(s.frames),
                  static_cast<unsigned long long>(points),
                  std::string(to_string(s.model.model)).c_str(), s.return_mode.c_str(),
                  o->out_dir.empty() ? "" : " into ", o->out_dir.empty() ? "" : o->out_dir.c_str());
      if (s.points_dropped > 0) {
        std::printf("warning: %llu points did not fit the frame buffer\n",
                    static_cast<unsigned long long>(s.points_dropped));
      }
    }
  });
}

}  // namespace ishot::tools
