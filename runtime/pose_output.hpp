#pragma once
// Where the runtime's poses go (config::Outputs): a JSON line on stdout, a CSV or TUM file and a
// UDP datagram, each with time, pose (map frame: x y z [m], quaternion qx qy qz qw), place,
// probability and latency; and the health line (JSON on stderr). Runs on the supervisor thread,
// never in a stage: the lines are made with nlohmann-json (a few allocations per line, once per
// scan and once per health period) and copied into fixed buffers; a failed write is counted,
// not fatal.
#include <cstdint>
#include <cstdio>
#include <string>

#include "config/vehicle_config.hpp"
#include "runtime/pipeline.hpp"

namespace ishot::runtime {

// A record as one line of compact JSON (numbers that read back to the same double: replays
// compare bit for bit). Returns the length written into `out` (truncated at its size, always
// terminated; 0 when memory ran out).
std::size_t format_pose_json(const PoseRecord& r, char* out, std::size_t size) noexcept;
std::size_t format_health_json(const PipelineStats& s, double uptime_s, bool final_line, char* out,
                               std::size_t size) noexcept;

class PoseOutputs {
 public:
  // Opens the pose file (writes the CSV header) and the UDP socket; throws std::runtime_error
  // naming the file or address.
  explicit PoseOutputs(const config::Outputs& config);
  ~PoseOutputs();
  PoseOutputs(const PoseOutputs&) = delete;
  PoseOutputs& operator=(const PoseOutputs&) = delete;

  void write(const PoseRecord& r) noexcept;
  void flush() noexcept;
  [[nodiscard]] uint64_t write_errors() const noexcept { return write_errors_; }

 private:
  config::Outputs config_;
  std::FILE* file_ = nullptr;
  bool tum_ = false;
  int udp_fd_ = -1;
  uint32_t udp_ip_ = 0;  // network byte order
  uint16_t udp_port_ = 0;
  uint64_t write_errors_ = 0;
};

}  // namespace ishot::runtime
