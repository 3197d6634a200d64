#include "runtime/pose_output.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <Eigen/Geometry>

namespace ishot::runtime {
namespace {

// snprintf that keeps `at` within the buffer.
template <typename... Args>
void append(char* out, std::size_t size, std::size_t& at, const char* format, Args... args) {
  if (at + 1 >= size) return;
  const int n = std::snprintf(out + at, size - at, format, args...);
  if (n > 0) at = std::min(size - 1, at + static_cast<std::size_t>(n));
}

void append_percentiles(char* out, std::size_t size, std::size_t& at, const char* name,
                        const PipelineStats::Percentiles& p, bool last) {
  append(out, size, at,
         "\"%s\": {\"n\": %llu, \"p50\": %.3f, \"p95\": %.3f, \"p99\": %.3f, \"max\": %.3f}%s",
         name, static_cast<unsigned long long>(p.count), p.p50, p.p95, p.p99, p.max,
         last ? "" : ", ");
}

double seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

}  // namespace

std::size_t format_pose_json(const PoseRecord& r, char* out, std::size_t size) noexcept {
  const localizer::LocalizeResult& l = r.result;
  const Eigen::Vector3d t = l.T_map_base.translation();
  const Eigen::Quaterniond q(l.T_map_base.linear());
  std::size_t at = 0;
  out[0] = '\0';
  append(
      out, size, at,
      "{\"scan\": %llu, \"t_start\": %.9f, \"t_end\": %.9f, \"success\": %s, \"status\": \"%s\", "
      "\"pose\": [%.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g], \"place_id\": %u, "
      "\"probability\": %.17g, \"icp_residual\": %.17g, \"latency_ms\": %.3f, ",
      static_cast<unsigned long long>(r.scan), seconds(r.scan_start_ns), seconds(r.scan_end_ns),
      l.success ? "true" : "false", localizer::to_string(l.status), t.x(), t.y(), t.z(), q.x(),
      q.y(), q.z(), q.w(), l.place_id, l.probability, l.icp_residual_m2, r.latency_ms);
  const auto& m = l.time_ms;
  append(out, size, at,
         "\"points\": %llu, \"lost_packets\": %llu, \"issues\": %u, \"candidates_tried\": %d, "
         "\"time_ms\": {\"prepare\": %.3f, \"describe\": %.3f, \"match\": %.3f, \"vote\": %.3f, "
         "\"verify\": %.3f, \"icp\": %.3f, \"total\": %.3f}}",
         static_cast<unsigned long long>(r.scan_points),
         static_cast<unsigned long long>(r.lost_packets), r.issues, l.candidates_tried, m.prepare,
         m.describe, m.match, m.vote, m.verify, m.icp, m.total);
  return at;
}

std::size_t format_health_json(const PipelineStats& s, double uptime_s, bool final_line, char* out,
                               std::size_t size) noexcept {
  std::size_t at = 0;
  out[0] = '\0';
  const auto u = [](uint64_t v) { return static_cast<unsigned long long>(v); };
  append(out, size, at,
         "{\"health\": \"%s\", \"uptime_s\": %.3f, \"packets\": {\"datagrams\": %llu, \"lidar\": "
         "%llu, \"encoder\": %llu, \"other\": %llu, \"malformed\": %llu, \"reordered\": %llu, "
         "\"duplicates\": %llu, \"lost\": %llu, \"clock_jumps\": %llu, \"dropped\": %llu}, "
         "\"encoder_stream\": {\"gaps\": %llu, \"missing\": %llu}, ",
         final_line ? "exit" : "running", uptime_s, u(s.datagrams), u(s.lidar_packets),
         u(s.encoder_samples), u(s.other), u(s.malformed), u(s.reordered), u(s.duplicates),
         u(s.lost_packets), u(s.clock_jumps), u(s.rx_dropped), u(s.encoder_gaps),
         u(s.encoder_missing));
  append(out, size, at,
         "\"scans\": {\"complete\": %llu, \"broken\": %llu, \"incomplete\": %llu, \"overflow\": "
         "%llu, \"superseded\": %llu, \"dropped_at_stop\": %llu}, \"localized\": %llu, "
         "\"not_localized\": %llu, \"budget_exhausted\": %llu, \"results_dropped\": %llu, "
         "\"first_localize_ms\": %.3f, \"latency_ms\": {",
         u(s.scans_complete), u(s.scans_broken), u(s.scans_incomplete), u(s.scans_overflow),
         u(s.scans_superseded), u(s.scans_dropped_stop), u(s.localized), u(s.not_localized),
         u(s.budget_exhausted), u(s.results_dropped), s.first_localize_ms);
  append_percentiles(out, size, at, "receive", s.receive, false);
  append_percentiles(out, size, at, "assemble", s.assemble, false);
  append_percentiles(out, size, at, "localize", s.localize, false);
  append_percentiles(out, size, at, "scan_to_pose", s.scan_to_pose, true);
  append(out, size, at, "}}");
  return at;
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
