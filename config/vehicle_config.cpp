#include "config/vehicle_config.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

namespace ishot::config {

namespace {

using E = VehicleConfigError;

template <typename T>
std::string str(const T& value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

template <typename T>
void check_at_least(const std::string& field, T value, T min) {
  if (value < min) throw E(field + " must be >= " + str(min) + ", got " + str(value));
}

template <typename T>
void check_range(const std::string& field, T value, T min, T max) {
  if (value < min || value > max) {
    throw E(field + " must be " + str(min) + ".." + str(max) + ", got " + str(value));
  }
}

// Written so that NaN fails too.
void check_finite_at_least(const std::string& field, double value, double min) {
  if (!(std::isfinite(value) && value >= min)) {
    throw E(field + " must be a finite number >= " + str(min) + ", got " + str(value));
  }
}

bool is_ipv4(const std::string& text) {
  in_addr address{};
  return ::inet_pton(AF_INET, text.c_str(), &address) == 1;  // dotted quad only
}

// "a.b.c.d:port", port 1..65535.
bool is_ipv4_endpoint(const std::string& text) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos || !is_ipv4(text.substr(0, colon))) return false;
  const std::string port = text.substr(colon + 1);
  if (port.empty() || port.size() > 5) return false;
  if (!std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return false;
  }
  const int value = std::stoi(port);
  return value >= 1 && value <= 65535;
}

void check_thread(const std::string& field, const platform::ThreadConfig& thread) {
  check_at_least(field + ".cpu", thread.cpu, -1);
  check_range(field + ".fifo_priority", thread.fifo_priority, 0, 99);
}

}  // namespace

void validate(const VehicleConfig& c) {
  // Map: the database and the mount are what localization cannot do without.
  if (c.map.db.empty()) throw E("map.db must be set (the place database of ishot build-map)");
  if (c.map.mount.empty()) throw E("map.mount must be set (the mount YAML of this vehicle)");

  const SensorInput& s = c.sensor;
  if (!is_ipv4(s.bind_address)) {
    throw E("sensor.bind_address must be an IPv4 address like 0.0.0.0 or 192.168.1.77, got '" +
            s.bind_address + "'");
  }
  if (s.lidar_port == 0) throw E("sensor.lidar_port must be 1..65535, got 0");
  if (s.encoder_port == 0) throw E("sensor.encoder_port must be 1..65535, got 0");
  if (s.lidar_port == s.encoder_port) {
    throw E("sensor.encoder_port must differ from sensor.lidar_port, both are " +
            str(s.lidar_port));
  }
  if (std::find(kSensorModelNames.begin(), kSensorModelNames.end(), s.sensor_model) ==
      kSensorModelNames.end()) {
    std::string names;
    for (const std::string_view n : kSensorModelNames)
      names += (names.empty() ? "" : ", ") + std::string(n);
    throw E("sensor.model must be one of " + names + ", got '" + s.sensor_model + "'");
  }
  // Below 64 KiB a VLP-16 (~1.9 MB/s) overflows the socket within tens of milliseconds.
  check_at_least("sensor.receive_buffer_bytes", s.receive_buffer_bytes, 64 * 1024);

  const Capacities& cap = c.capacities;
  check_range<std::size_t>("capacities.packets_in_flight", cap.packets_in_flight, 64,
                           std::size_t{1} << 22);
  check_range<std::size_t>("capacities.points_per_scan", cap.points_per_scan, 10'000, 50'000'000);
  check_at_least<std::size_t>("capacities.results_in_flight", cap.results_in_flight, 1);

  const StageThreads& t = c.threads;
  check_thread("threads.receive", t.receive);
  check_thread("threads.assemble", t.assemble);
  check_thread("threads.localize", t.localize);
  check_range("threads.workers", t.workers, 1, 64);
  check_at_least("threads.first_worker_cpu", t.first_worker_cpu, -1);

  const Outputs& o = c.outputs;
  if (!o.pose_file.empty()) {
    const std::string ext = std::filesystem::path(o.pose_file).extension().string();
    if (ext != ".csv" && ext != ".tum") {
      throw E("outputs.pose_file must end in .csv or .tum (the format), got '" + o.pose_file + "'");
    }
  }
  if (!o.udp.empty() && !is_ipv4_endpoint(o.udp)) {
    throw E("outputs.udp must be IPv4:port like 192.168.1.10:5600, got '" + o.udp + "'");
  }
  check_finite_at_least("outputs.health_period_s", o.health_period_s, 0.0);

  const localizer::LocalizerConfig& l = c.localize.localizer;
  check_at_least("capacities.max_keypoints", l.max_keypoints, 0);
  const double xi = c.localize.voter.xi;
  if (!(xi > 0.0 && xi < 1.0))
    throw E("localize.xi must be in (0, 1) (a probability), got " + str(xi));
  check_at_least("localize.max_candidates", l.max_candidates, 1);
  check_range("localize.rotations", c.localize.rotations, 1, 100);
  if (!(std::isfinite(l.max_range_m) && l.max_range_m > 0.0f)) {
    throw E("localize.max_range_m must be a finite number > 0, got " + str(l.max_range_m));
  }
  const double dense = l.dense_fallback.accept_residual_m2;
  if (!(std::isfinite(dense) && dense > 0.0)) {
    throw E("localize.dense_residual_m2 must be a finite number > 0 [m^2], got " + str(dense));
  }
  if (!(l.max_free_space_violation >= 0.0 && l.max_free_space_violation <= 1.0)) {
    throw E("localize.max_free_space_violation must be in [0, 1] (a share; 1 = no test), got " +
            str(l.max_free_space_violation));
  }
  if (!(l.min_weakest_constraint >= 0.0 && l.min_weakest_constraint <= 1.0)) {
    throw E("localize.min_weakest_constraint must be in [0, 1] (a share; 0 = no test), got " +
            str(l.min_weakest_constraint));
  }
  check_range("localize.competitors", l.uniqueness.competitors, 0, 100);
  check_finite_at_least("localize.time_budget_ms", l.time_budget_ms, 0.0);
  check_finite_at_least("localize.search_fit_ratio", l.search_accept_fit_ratio, 0.0);
  if (!(std::isfinite(l.search_accept_residual_m2) && l.search_accept_residual_m2 > 0.0)) {
    throw E("localize.search_residual_m2 must be a finite number > 0 [m^2], got " +
            str(l.search_accept_residual_m2));
  }

  check_at_least("warmup_scans", c.warmup_scans, 0);
  check_finite_at_least("test_localize_delay_s", c.test_localize_delay_s, 0.0);
}

}  // namespace ishot::config
