#include "runtime/pose_output.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace ishot::runtime {
namespace {

using Json = nlohmann::ordered_json;  // keys in the order written

double seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

// Times to three decimals (ms to the microsecond, s to the millisecond), as measured; the pose
// and the localizer's measures stay exact.
double thousandths(double v) { return std::round(v * 1e3) / 1e3; }

Json percentiles_json(const PipelineStats::Percentiles& p) {
  return {{"n", p.count},
          {"p50", thousandths(p.p50)},
          {"p95", thousandths(p.p95)},
          {"p99", thousandths(p.p99)},
          {"max", thousandths(p.max)}};
}

// `j` as one line into out (truncated at its size, always terminated); its length.
std::size_t write_line(const Json& j, char* out, std::size_t size) {
  const std::string text = j.dump();
  const std::size_t n = std::min(text.size(), size - 1);
  std::memcpy(out, text.data(), n);
  out[n] = '\0';
  return n;
}

}  // namespace

std::size_t format_pose_json(const PoseRecord& r, char* out, std::size_t size) noexcept {
  if (size == 0) return 0;
  out[0] = '\0';
  try {
    const localizer::LocalizeResult& l = r.result;
    const Eigen::Vector3d t = l.T_map_base.translation();
    const Eigen::Quaterniond q(l.T_map_base.linear());
    const auto& m = l.time_ms;
    Json j;
    j["scan"] = r.scan;
    j["t_start"] = seconds(r.scan_start_ns);
    j["t_end"] = seconds(r.scan_end_ns);
    j["success"] = l.success;
    j["status"] = localizer::to_string(l.status);
    j["pose"] = {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
    j["place_id"] = l.place_id;
    j["probability"] = l.probability;
    j["icp_residual"] = l.icp_residual_m2;
    j["latency_ms"] = thousandths(r.latency_ms);
    j["points"] = r.scan_points;
    j["lost_packets"] = r.lost_packets;
    j["issues"] = r.issues;
    j["candidates_tried"] = l.candidates_tried;
    j["time_ms"] = {{"prepare", thousandths(m.prepare)}, {"describe", thousandths(m.describe)},
                    {"match", thousandths(m.match)},     {"vote", thousandths(m.vote)},
                    {"verify", thousandths(m.verify)},   {"icp", thousandths(m.icp)},
                    {"total", thousandths(m.total)}};
    return write_line(j, out, size);
  } catch (...) {  // out of memory: no line rather than a broken one
    return 0;
  }
}

std::size_t format_health_json(const PipelineStats& s, double uptime_s, bool final_line, char* out,
                               std::size_t size) noexcept {
  if (size == 0) return 0;
  out[0] = '\0';
  try {
    Json j;
    j["health"] = final_line ? "exit" : "running";
    j["uptime_s"] = thousandths(uptime_s);
    j["packets"] = {{"datagrams", s.datagrams},     {"lidar", s.lidar_packets},
                    {"encoder", s.encoder_samples}, {"other", s.other},
                    {"malformed", s.malformed},     {"reordered", s.reordered},
                    {"duplicates", s.duplicates},   {"lost", s.lost_packets},
                    {"clock_jumps", s.clock_jumps}, {"dropped", s.rx_dropped}};
    j["encoder_stream"] = {{"gaps", s.encoder_gaps}, {"missing", s.encoder_missing}};
    j["scans"] = {{"complete", s.scans_complete},     {"broken", s.scans_broken},
                  {"incomplete", s.scans_incomplete}, {"overflow", s.scans_overflow},
                  {"superseded", s.scans_superseded}, {"dropped_at_stop", s.scans_dropped_stop}};
    j["localized"] = s.localized;
    j["not_localized"] = s.not_localized;
    j["budget_exhausted"] = s.budget_exhausted;
    j["results_dropped"] = s.results_dropped;
    j["first_localize_ms"] = thousandths(s.first_localize_ms);
    j["latency_ms"] = {{"receive", percentiles_json(s.receive)},
                       {"assemble", percentiles_json(s.assemble)},
                       {"localize", percentiles_json(s.localize)},
                       {"scan_to_pose", percentiles_json(s.scan_to_pose)}};
    return write_line(j, out, size);
  } catch (...) {
    return 0;
  }
}

PoseOutputs::PoseOutputs(const config::Outputs& config) : config_(config) {
  if (!config.pose_file.empty()) {
    tum_ = config.pose_file.size() >= 4 &&
           config.pose_file.compare(config.pose_file.size() - 4, 4, ".tum") == 0;
    file_ = std::fopen(config.pose_file.c_str(), "w");
    if (file_ == nullptr) {
      throw std::runtime_error("outputs.pose_file: cannot write '" + config.pose_file +
                               "': " + std::strerror(errno));
    }
    if (!tum_) {
      std::fputs("scan,t_end_s,success,x,y,z,qx,qy,qz,qw,place_id,probability,latency_ms\n", file_);
    }
  }
  if (!config.udp.empty()) {
    const std::size_t colon = config.udp.rfind(':');
    in_addr address{};
    const std::string host = config.udp.substr(0, colon == std::string::npos ? 0 : colon);
    const long port =
        colon == std::string::npos ? 0 : std::strtol(config.udp.c_str() + colon + 1, nullptr, 10);
    if (inet_pton(AF_INET, host.c_str(), &address) != 1 || port < 1 || port > 65535) {
      throw std::runtime_error("outputs.udp: '" + config.udp + "' is not address:port");
    }
    udp_fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (udp_fd_ < 0) {
      throw std::runtime_error(std::string("outputs.udp: socket() failed: ") +
                               std::strerror(errno));
    }
    udp_ip_ = address.s_addr;
    udp_port_ = static_cast<uint16_t>(port);
  }
}

PoseOutputs::~PoseOutputs() {
  if (file_ != nullptr) std::fclose(file_);
  if (udp_fd_ >= 0) ::close(udp_fd_);
}

void PoseOutputs::write(const PoseRecord& r) noexcept {
  char line[1024];
  const std::size_t n = format_pose_json(r, line, sizeof line);
  if (config_.json_stdout) {
    if (std::fwrite(line, 1, n, stdout) != n || std::fputc('\n', stdout) == EOF) ++write_errors_;
    std::fflush(stdout);
  }
  if (udp_fd_ >= 0) {
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(udp_port_);
    to.sin_addr.s_addr = udp_ip_;
    if (::sendto(udp_fd_, line, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) !=
        static_cast<ssize_t>(n)) {
      ++write_errors_;
    }
  }
  if (file_ != nullptr) {
    const localizer::LocalizeResult& l = r.result;
    const Eigen::Vector3d t = l.T_map_base.translation();
    const Eigen::Quaterniond q(l.T_map_base.linear());
    int written = 0;
    if (tum_) {
      if (l.success) {
        written =
            std::fprintf(file_, "%.9f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", seconds(r.scan_end_ns),
                         t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
      }
    } else {
      written = std::fprintf(
          file_, "%llu,%.9f,%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%u,%.6g,%.3f\n",
          static_cast<unsigned long long>(r.scan), seconds(r.scan_end_ns), l.success ? 1 : 0, t.x(),
          t.y(), t.z(), q.x(), q.y(), q.z(), q.w(), l.place_id, l.probability, r.latency_ms);
    }
    if (written < 0 || std::fflush(file_) != 0) ++write_errors_;
  }
}

void PoseOutputs::flush() noexcept {
  std::fflush(stdout);
  if (file_ != nullptr) std::fflush(file_);
}

}  // namespace ishot::runtime
