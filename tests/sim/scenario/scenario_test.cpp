// ishot simulate's scenario folder: layout, every recording decodes cleanly with the driver,
// decoded static-scan points placed with the ground truth lie on the world's surfaces, and the
// output is a pure function of the seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "config/mount_yaml.hpp"
#include "driver/decode/encoder_datagram.hpp"
#include "driver/decode/encoder_track.hpp"
#include "driver/io/capture_replay.hpp"
#include "driver/io/pcap_reader.hpp"
#include "sim/scenario/scenario.hpp"
#include "tests/support/temp_dir.hpp"

namespace ishot::sim {
namespace {

std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<Eigen::Isometry3d> read_ground_truth(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "scan,x,y,z,qx,qy,qz,qw");
  std::vector<Eigen::Isometry3d> poses;
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream f(line);
    int scan;
    double x, y, z, qx, qy, qz, qw;
    f >> scan >> x >> y >> z >> qx >> qy >> qz >> qw;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(x, y, z);
    poses.push_back(T);
  }
  return poses;
}

// One tiny scenario (shortened: 1 scan per set, a 20 m route) generated once, checked three ways.
class TinyScenario : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir() / "tiny";
    config_ = scenario_preset(ScenarioSize::kTiny, 11);
    config_.route.max_length_m = 20.0;
    config_.calibration_drive_s = 2.0;
    config_.train.scans = 1;
    report_ = generate_scenario(config_, dir_);
  }
  void layout();
  void decodes_cleanly();
  void points_on_surfaces();
  std::filesystem::path dir_;
  ScenarioConfig config_;
  ScenarioReport report_;
};

TEST_F(TinyScenario, LayoutDecodingAndGeometry) {
  {
    SCOPED_TRACE("layout");
    layout();
  }
  {
    SCOPED_TRACE("decoding");
    decodes_cleanly();
  }
  {
    SCOPED_TRACE("geometry");
    points_on_surfaces();
  }
}

void TinyScenario::layout() {
  for (const char* f : {"scenario.yaml",
                        "map/drive.pcap",
                        "map/trajectory.tum",
                        "map/mount.yaml",
                        "calibration/drive.pcap",
                        "calibration/trajectory.tum",
                        "calibration/mount.yaml",
                        "train/scan_000.pcap",
                        "train/ground_truth.csv",
                        "train/mount.yaml",
                        "test/gator/scan_000.pcap",
                        "test/gator/ground_truth.csv",
                        "test/gator/mount.yaml",
                        "test/pole/scan_000.pcap",
                        "test/pole/scan_000.mount.yaml",
                        "test/pole/ground_truth.csv",
                        "test/occlusion/scan_000.pcap",
                        "test/occlusion/ground_truth.csv",
                        "test/occlusion/mount.yaml",
                        "truth/intensity.yaml",
                        "truth/site.png",
                        "truth/scans.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(dir_ / f)) << f;
  }
  EXPECT_EQ(read_ground_truth(dir_ / "train" / "ground_truth.csv").size(), 1u);
  EXPECT_EQ(report_.recordings, 6);
  const std::string yaml = read_all(dir_ / "scenario.yaml");
  EXPECT_NE(yaml.find("seed: 11"), std::string::npos);
  EXPECT_NE(yaml.find("size: tiny"), std::string::npos);
}

void TinyScenario::decodes_cleanly() {
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir_)) {
    if (entry.path().extension() != ".pcap") continue;
    driver::CaptureReplay replay(entry.path());
    const driver::CaptureSummary s = replay.run({});
    EXPECT_EQ(s.malformed_packets, 0u) << entry.path();
    EXPECT_EQ(s.other_packets, 0u) << entry.path();
    EXPECT_EQ(s.lost_packets, 0u) << entry.path();
    EXPECT_EQ(s.model.model, driver::SensorModel::kVlp16) << entry.path();
    EXPECT_GT(s.lidar_packets, 1400u) << entry.path();  // >= 2 s at 754 packets/s
    EXPECT_GT(s.position_packets, 0u) << entry.path();
    EXPECT_EQ(s.encoder.accepted, s.encoder_packets) << entry.path();
    EXPECT_NEAR(s.rpm, 600.0, 3.0) << entry.path();
  }
}

// The median distance to the world's surfaces of the points of `set`'s scan 0 (every 5th), each
// placed with the ground-truth pose and the mount angle from the recording's own encoder stream
// (mount.yaml's model); `points` gets how many were measured.
double median_surface_distance_m(const World& world, const std::filesystem::path& set,
                                 std::size_t& points) {
  const MountModel mount = config::read_mount_yaml(set / "mount.yaml");
  const Eigen::Isometry3d T_world_base = read_ground_truth(set / "ground_truth.csv").at(0);
  const auto pcap = set / "scan_000.pcap";
  driver::EncoderTrackConfig track_config;
  track_config.capacity_samples = 20000;
  track_config.encoder_to_host_offset_ns = mount.encoder_to_lidar_offset_ns;
  track_config.zero_offset_rad = mount.zero_offset_rad;
  track_config.direction = mount.direction;
  driver::EncoderTrack track(track_config);
  {
    driver::PcapReader reader(pcap);
    while (const auto d = reader.next()) {
      if (const auto sample = driver::parse_encoder_datagram(d->payload)) (void)track.push(*sample);
    }
  }
  EXPECT_GT(track.size(), 1000u);
  std::vector<double> distances;
  std::size_t index = 0;
  driver::CaptureReplay replay(pcap);
  (void)replay.run([&](uint64_t, const driver::PointCloud& cloud) {
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (index++ % 5 != 0) continue;
      const auto theta = track.angle_at(cloud.t_ns[i]);
      if (!theta) continue;
      const Eigen::Vector3d p_lidar(cloud.x[i], cloud.y[i], cloud.z[i]);
      const Eigen::Vector3d p_world = T_world_base * mount.T_base_lidar(*theta) * p_lidar;
      distances.push_back(world.distance_to_surface(p_world));
    }
  });
  points = distances.size();
  if (distances.empty()) return 1e9;
  std::nth_element(distances.begin(),
                   distances.begin() + static_cast<std::ptrdiff_t>(distances.size() / 2),
                   distances.end());
  return distances[distances.size() / 2];
}

// Points of the gator scan lie on the world's surfaces.
void TinyScenario::points_on_surfaces() {
  const World world(config_.world, config_.seed);
  std::size_t points = 0;
  const double median = median_surface_distance_m(world, dir_ / "test/gator", points);
  ASSERT_GT(points, 10000u);
  EXPECT_LT(median, 0.05) << "median point-to-surface distance [m]";
  RecordProperty("median_point_to_surface_m", std::to_string(median));
  std::printf("median point-to-surface distance of the gator scan: %.4f m over %zu points\n",
              median, points);
}

ScenarioConfig minimal(uint64_t seed, int threads) {
  ScenarioConfig c = scenario_preset(ScenarioSize::kTiny, seed);
  c.route.max_length_m = 6.0;
  c.calibration_drive_s = 1.0;
  c.scan_duration_s = 1.5;
  c.train.scans = 1;
  c.gator.scans = c.pole.scans = 0;
  c.occlusion.scans = 1;
  c.threads = threads;
  return c;
}

TEST(Scenario, SameSeedSameBytesWhateverTheThreadCountAndOtherSeedsDiffer) {
  const auto root = test::temp_dir();
  (void)generate_scenario(minimal(5, 2), root / "a");
  (void)generate_scenario(minimal(5, 1), root / "b");
  (void)generate_scenario(minimal(6, 2), root / "c");
  std::size_t compared = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(root / "a")) {
    if (!entry.is_regular_file()) continue;
    const auto relative = std::filesystem::relative(entry.path(), root / "a");
    ASSERT_TRUE(std::filesystem::exists(root / "b" / relative)) << relative;
    EXPECT_EQ(read_all(entry.path()), read_all(root / "b" / relative)) << relative;
    ++compared;
  }
  EXPECT_GE(compared, 12u);
  EXPECT_NE(read_all(root / "a/map/drive.pcap"), read_all(root / "c/map/drive.pcap"));
  EXPECT_NE(read_all(root / "a/truth/intensity.yaml"), read_all(root / "c/truth/intensity.yaml"));
  // Each scan's own draws follow the seed too: the occlusion scan faces another way.
  const auto yaw_deg = [](const Eigen::Isometry3d& T) {
    return std::atan2(T.linear()(1, 0), T.linear()(0, 0)) * 180.0 / 3.141592653589793;
  };
  const auto a = read_ground_truth(root / "a/test/occlusion/ground_truth.csv");
  const auto c = read_ground_truth(root / "c/test/occlusion/ground_truth.csv");
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(c.size(), 1u);
  const double turn = std::abs(std::remainder(yaw_deg(a[0]) - yaw_deg(c[0]), 360.0));
  EXPECT_GT(turn, 1.0) << yaw_deg(a[0]) << " vs " << yaw_deg(c[0]);
}

TEST(Scenario, OcclusionScansHaveCloseOccludersTheMapLacks) {
  const auto root = test::temp_dir();
  ScenarioConfig c = minimal(9, 2);
  c.occluders_min = c.occluders_max = 3;
  (void)generate_scenario(c, root);
  std::ifstream csv(root / "truth/scans.csv");
  std::string line;
  bool found = false;
  while (std::getline(csv, line)) {
    if (line.rfind("occlusion,0,", 0) != 0) continue;
    // The tenth column counts the scan's occluders.
    std::size_t at = 0;
    for (int comma = 0; comma < 9; ++comma) at = line.find(',', at) + 1;
    found = line.compare(at, 2, "3,") == 0;
  }
  EXPECT_TRUE(found);
  // The occluders stand 1.2-3.5 m away: the occlusion scan has many returns that close.
  std::size_t close = 0, total = 0;
  driver::CaptureReplay replay(root / "test/occlusion/scan_000.pcap");
  (void)replay.run([&](uint64_t, const driver::PointCloud& cloud) {
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const double r =
          std::sqrt(cloud.x[i] * cloud.x[i] + cloud.y[i] * cloud.y[i] + cloud.z[i] * cloud.z[i]);
      close += r < 3.6;
      ++total;
    }
  });
  EXPECT_GT(close, total / 50) << close << " of " << total;
}

}  // namespace
}  // namespace ishot::sim

namespace ishot::sim {
namespace {

// `c` generated into root/without, then with `add` putting a set into it into root/with: that set
// is drawn last, so the occlusion scan keeps its bytes.
template <class Add>
void generate_without_and_with(ScenarioConfig c, const std::filesystem::path& root,
                               const std::string& set, Add add) {
  (void)generate_scenario(c, root / "without");
  EXPECT_FALSE(std::filesystem::exists(root / "without/test" / set));
  add(c);
  (void)generate_scenario(c, root / "with");
  EXPECT_EQ(read_all(root / "with/test/occlusion/scan_000.pcap"),
            read_all(root / "without/test/occlusion/scan_000.pcap"))
      << set;
}

// The offroute set: vehicle scans 8-15 m from every part of the mapping route, which the other
// sets do not feel (their recordings keep their bytes).
TEST(Scenario, OffrouteScansStandOffTheMappingRoute) {
  const auto root = test::temp_dir();
  ScenarioConfig c = minimal(9, 2);
  c.world = scenario_preset(ScenarioSize::kSmall, 9).world;  // enough structures to hide behind
  c.route.max_length_m = 60.0;
  generate_without_and_with(c, root, "offroute",
                            [](ScenarioConfig& with) { with.offroute.scans = 3; });

  std::vector<Eigen::Vector2d> route;  // the mapping drive's positions, every 0.1 s
  {
    std::ifstream tum(root / "with/map/trajectory.tum");
    std::string row;
    while (std::getline(tum, row)) {
      if (row.empty() || row[0] == '#') continue;
      std::istringstream f(row);
      double t, x, y;
      f >> t >> x >> y;
      route.emplace_back(x, y);
    }
  }
  ASSERT_GT(route.size(), 10u);
  const auto scans = read_ground_truth(root / "with/test/offroute/ground_truth.csv");
  ASSERT_EQ(scans.size(), 3u);
  for (const Eigen::Isometry3d& T : scans) {
    double nearest = 1e9;
    for (const Eigen::Vector2d& p : route) {
      nearest = std::min(nearest, (p - T.translation().head<2>()).norm());
    }
    EXPECT_GE(nearest, 8.0);
    EXPECT_LE(nearest, 15.5);  // the offset, plus the spacing of the drive's samples
  }
  std::ifstream csv(root / "with/truth/scans.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line,
            "set,scan,x,y,z,yaw_deg,sensor_height_m,route_distance_m,route_visibility,occluders,"
            "removed,lost_packets,reordered_packets,returns");
  int offroute = 0;
  std::vector<double> hidden, open;  // the route visibility of the odd and the even scans
  while (std::getline(csv, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream f(line);
    std::string set;
    double scan, x, y, z, yaw, height, distance, visibility;
    f >> set >> scan >> x >> y >> z >> yaw >> height >> distance >> visibility;
    EXPECT_GE(visibility, 0.0);
    EXPECT_LE(visibility, 1.0);
    if (set == "offroute") {
      ++offroute;
      EXPECT_GE(distance, 8.0);
      EXPECT_LE(distance, 15.0);
      (static_cast<int>(scan) % 2 == 1 ? hidden : open).push_back(visibility);
    } else {
      EXPECT_LE(distance, 10.0) << set;  // the other sets stand within 10 m of the route
    }
  }
  EXPECT_EQ(offroute, 3);
  // The odd scan is the least visible of many candidates: less visible than the open ones.
  ASSERT_EQ(hidden.size(), 1u);
  ASSERT_EQ(open.size(), 2u);
  EXPECT_LT(hidden[0], std::min(open[0], open[1]));
}

// The changed set: vehicle scans near the route of a site whose movable things changed; the
// other sets keep their bytes, and each changed scan says what changed around it.
TEST(Scenario, ChangedScansSeeASiteThatChangedSinceTheMapping) {
  const auto root = test::temp_dir();
  ScenarioConfig c = minimal(9, 2);
  c.world = scenario_preset(ScenarioSize::kSmall, 9).world;  // parked vehicles and containers
  c.route.max_length_m = 60.0;
  generate_without_and_with(c, root, "changed", [](ScenarioConfig& with) {
    with.changed.scans = 2;
    with.site_changes.changed_min = with.site_changes.changed_max = 1.0;  // all movable in view
    with.site_changes.view_m = 200.0;
    with.changed.odd_scans_packet_loss = with.changed.odd_scans_packet_reorder = 0.02;  // ~20
  });
  EXPECT_EQ(read_ground_truth(root / "with/test/changed/ground_truth.csv").size(), 2u);
  std::ifstream csv(root / "with/truth/scans.csv");
  std::string line;
  int changed = 0;
  while (std::getline(csv, line)) {
    if (line.rfind("changed,", 0) != 0) continue;
    ++changed;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream f(line);
    std::string set;
    double scan, x, y, z, yaw, height, distance, visibility;
    int occluders = -1, removed = -1, lost = -1, reordered = -1;
    f >> set >> scan >> x >> y >> z >> yaw >> height >> distance >> visibility >> occluders >>
        removed >> lost >> reordered;
    // The odd scan's recording lost packets and got some late; the even one's all in order.
    if (static_cast<int>(scan) % 2 == 1) {
      EXPECT_GT(lost, 0) << line;
      EXPECT_GT(reordered, 0) << line;
    } else {
      EXPECT_EQ(lost, 0) << line;
      EXPECT_EQ(reordered, 0) << line;
    }
    EXPECT_LE(distance, 10.0);
    EXPECT_GE(removed, 4) << line;        // the small site's vehicles, at least
    EXPECT_GE(occluders, 1 + 1) << line;  // a person and a new arrival, at least
  }
  EXPECT_EQ(changed, 2);
}

// The dual set: vehicle scans recorded in dual-return mode, which the driver reads as such: one
// point per echo, so besides the echoes that are both strongest and last (most surfaces) it has
// the second echoes (edges, gaps), which a strongest-return scan lacks; the other sets keep their
// bytes, and truth/scans.csv says which returns each scan has.
TEST(Scenario, DualScansAreRecordedInDualReturnMode) {
  const auto root = test::temp_dir();
  ScenarioConfig c = minimal(4, 2);
  generate_without_and_with(c, root, "dual", [](ScenarioConfig& with) { with.dual.scans = 1; });
  EXPECT_EQ(read_ground_truth(root / "with/test/dual/ground_truth.csv").size(), 1u);
  struct Count {
    std::string mode;
    uint64_t points = 0, both = 0, not_both = 0;
  };
  const auto count = [](const std::filesystem::path& pcap) {
    Count n;
    driver::CaptureReplay replay(pcap);
    const driver::CaptureSummary s = replay.run([&](uint64_t, const driver::PointCloud& cloud) {
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        ++n.points;
        ++(cloud.return_flags[i] == driver::kReturnBoth ? n.both : n.not_both);
      }
    });
    EXPECT_EQ(s.malformed_packets, 0u) << pcap;
    EXPECT_EQ(s.lost_packets, 0u) << pcap;
    n.mode = s.return_mode;
    return n;
  };
  const Count dual = count(root / "with/test/dual/scan_000.pcap");
  const Count single = count(root / "with/test/occlusion/scan_000.pcap");
  EXPECT_EQ(dual.mode, "dual");
  EXPECT_EQ(single.mode, "strongest");
  EXPECT_GT(dual.both, 0.8 * static_cast<double>(dual.points));  // one echo: flagged both
  EXPECT_GT(dual.not_both, 100u);  // strongest, last or second of a firing with two echoes
  EXPECT_EQ(single.both, 0u);      // strongest-return mode flags every point strongest
  EXPECT_GT(single.points, 10000u);
  // Its points lie on the world's surfaces as a strongest-return scan's do: the firing times and
  // azimuths of a block pair are the simulator's and the driver's alike.
  std::size_t on_surface = 0;
  const World world(c.world, c.seed);
  const double dual_median = median_surface_distance_m(world, root / "with/test/dual", on_surface);
  EXPECT_GT(on_surface, 10000u);
  std::size_t single_points = 0;
  const double single_median =
      median_surface_distance_m(world, root / "with/test/occlusion", single_points);
  std::printf("median point-to-surface distance: dual %.4f m, strongest %.4f m\n", dual_median,
              single_median);
  EXPECT_LT(dual_median, 0.05);
  std::printf("dual scan: %llu points, %llu of two-echo firings; strongest scan: %llu points\n",
              static_cast<unsigned long long>(dual.points),
              static_cast<unsigned long long>(dual.not_both),
              static_cast<unsigned long long>(single.points));
  std::ifstream csv(root / "with/truth/scans.csv");
  std::string line;
  std::getline(csv, line);
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    const std::string returns = line.substr(line.rfind(',') + 1);
    EXPECT_EQ(returns, line.rfind("dual,", 0) == 0 ? "dual" : "strongest") << line;
  }
  EXPECT_EQ(rows, 3);  // train, occlusion, dual
}

}  // namespace
}  // namespace ishot::sim
