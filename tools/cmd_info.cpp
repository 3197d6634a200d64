// ishot info: what is in a capture, without writing anything.
#include <cstdio>
#include <iostream>
#include <memory>

#include "tools/commands.hpp"
#include "tools/replay_options.hpp"
#include "workflow/reports.hpp"

namespace ishot::tools {
namespace {

void print_text(const ReplayOptions& o, const driver::CaptureSummary& s) {
  const auto u = [](uint64_t v) { return static_cast<unsigned long long>(v); };  // for %llu
  std::printf("capture          %s\n", o.capture.c_str());
  std::printf(
      "packets          lidar %llu, position %llu, encoder %llu, other %llu, malformed %llu\n",
      u(s.lidar_packets), u(s.position_packets), u(s.encoder_packets),
      u(s.other_packets + s.pcap.non_udp),
      u(s.malformed_packets + s.pcap.malformed + s.pcap.truncated));
  std::printf("sensor           %s (product byte 0x%02X)%s\n",
              std::string(to_string(s.model.model)).c_str(), s.product_id,
              s.model.product_id_agrees ? "" : " - product byte overruled");
  std::printf("                 %s\n", s.model.reason.c_str());
  std::printf("return mode      %s\n", s.return_mode.c_str());
  std::printf("rotation         %.1f rpm, %.2f rotations, %llu frames (first and last partial)\n",
              s.rpm, s.rpm / 60.0 * s.duration_s(), u(s.frames));
  std::printf("duration         %.3f s of LiDAR data\n", s.duration_s());
  std::printf(
      "gaps             %llu lost packets in %llu gaps, %llu reordered and %llu duplicate packets "
      "dropped\n",
      u(s.lost_packets), u(s.gaps), u(s.reordered_dropped), u(s.duplicates_dropped));
  std::printf("position         %llu with a valid $GPRMC, PPS %s\n", u(s.gprmc_valid),
              s.last_pps.empty() ? "n/a" : s.last_pps.c_str());
  if (s.encoder_packets > 0) {
    std::printf(
        "encoder          %llu samples accepted, %u counts/rev, %.2f mount rotations, %llu gaps, "
        "%llu missing sequence numbers, %llu backwards, %llu duplicates\n",
        u(s.encoder.accepted), s.encoder_counts_per_rev, s.mount_rotations, u(s.encoder.gaps),
        u(s.encoder.missing_sequences), u(s.encoder.backwards), u(s.encoder.duplicates));
  }
  if (s.pcap.file_truncated)
    std::printf("warning          the capture file ends inside a record (truncated)\n");
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto options = std::make_shared<ReplayOptions>();
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("info",
                                     "Summarise a capture: packets per kind, sensor model, return "
                                     "mode, rpm, rotations, duration, gaps");
  options->add_to(*cmd);
  cmd->add_flag("--json", *json, "Print one JSON object instead of text");
  cmd->callback([options, json] {
    driver::CaptureReplay replay(options->capture, options->to_config());
    const driver::CaptureSummary summary = replay.run({});
    if (*json)
      std::puts(workflow::capture_summary_json(summary).c_str());
    else
      print_text(*options, summary);
  });
}

}  // namespace ishot::tools
