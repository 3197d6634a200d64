// `ishot replay` and `ishot run` as a user runs them, on the tiny scenario (tests/support/
// tiny_map.hpp): a fast replay localizes each test scan bit for bit as `ishot localize` does; a
// live run on loopback, fed by `ishot stream` in real time, localizes the streamed scans where
// the offline path does with nothing dropped and stops cleanly on SIGINT; bad input exits 2.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "driver/io/udp_source.hpp"
#include "tests/support/run_ishot.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/support/tiny_map.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using ishot::test::CommandResult;
using ishot::test::run_ishot;

// The pose [x y z qx qy qz qw] of a pose line.
std::vector<double> pose_of(const std::string& line) {
  return nlohmann::json::parse(line)["pose"].get<std::vector<double>>();
}

// The lines of the runtime's pose output and its health lines (compact JSON, one per line).
constexpr const char* kPoseLine = "{\"scan\":";
constexpr const char* kExitLine = "{\"health\":\"exit\"";
constexpr const char* kRunningLine = "{\"health\":\"running\"";

std::vector<std::string> lines_with(const std::string& text, const std::string& needle) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find(needle) != std::string::npos) out.push_back(line);
  }
  return out;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct TestScan {
  const char* set;
  const char* mount;  // beside the scan
};
constexpr TestScan kScans[] = {
    {"gator", "mount.yaml"}, {"occlusion", "mount.yaml"}, {"pole", "scan_000.mount.yaml"}};

// Poses as [x y z qx qy qz qw]: translation distance [m] and rotation angle [deg] between two.
double distance_m(const std::vector<double>& a, const std::vector<double>& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}
double angle_deg(const std::vector<double>& a, const std::vector<double>& b) {
  const double dot = std::abs(a[3] * b[3] + a[4] * b[4] + a[5] * b[5] + a[6] * b[6]);
  return 2.0 * std::acos(std::min(1.0, dot)) * 180.0 / M_PI;
}

class RuntimeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(ishot::test::ishot_binary())) GTEST_SKIP() << "no ishot binary";
    map_ = ishot::test::tiny_map();
    ASSERT_TRUE(map_.ok()) << map_.log;
  }
  [[nodiscard]] fs::path scan(const TestScan& s) const {
    return map_.dir / "test" / s.set / "scan_000.pcap";
  }
  [[nodiscard]] fs::path mount(const TestScan& s) const {
    return map_.dir / "test" / s.set / s.mount;
  }
  // scan 0 of the set's ground_truth.csv (scan,x,y,z,qx,qy,qz,qw; map frame).
  [[nodiscard]] std::vector<double> ground_truth(const TestScan& s) const {
    std::stringstream in(read_text(map_.dir / "test" / s.set / "ground_truth.csv"));
    std::string header, row;
    std::getline(in, header);
    std::getline(in, row);
    std::vector<double> v;
    std::stringstream fields(row);
    for (std::string f; std::getline(fields, f, ',');) v.push_back(std::strtod(f.c_str(), nullptr));
    return v.size() == 8 ? std::vector<double>(v.begin() + 1, v.end()) : std::vector<double>{};
  }
  ishot::test::TinyMap map_;
};

TEST_F(RuntimeCli, FastReplayLocalizesBitForBitAsLocalize) {
  for (const TestScan& s : kScans) {
    SCOPED_TRACE(s.set);
    const std::string args = map_.map_args() + " --mount " + mount(s).string() + " ";
    const CommandResult offline = run_ishot("localize " + args + scan(s).string() + " --json");
    ASSERT_EQ(offline.exit_code, 0) << offline.out;
    const CommandResult replay = run_ishot("replay " + args + scan(s).string() + " --fast");
    ASSERT_EQ(replay.exit_code, 0) << replay.out;
    const std::vector<std::string> poses = lines_with(replay.out, kPoseLine);
    // One complete scan (the recording's 2.3 turns hold two and a bit); the rest is counted.
    ASSERT_EQ(poses.size(), 1u) << replay.out;
    // Parsed, both print numbers that read back to the same double: bit for bit.
    const nlohmann::json live = nlohmann::json::parse(poses[0]);
    const nlohmann::json ref = nlohmann::json::parse(offline.out);
    for (const char* key : {"success", "pose", "place_id", "probability", "icp_residual"}) {
      EXPECT_EQ(live[key], ref[key]) << key;
    }
    const std::vector<std::string> exit = lines_with(replay.out, kExitLine);
    ASSERT_EQ(exit.size(), 1u) << replay.out;
    const nlohmann::json health = nlohmann::json::parse(exit[0]);
    EXPECT_EQ(health["scans"]["complete"], 1) << exit[0];
    EXPECT_EQ(health["scans"]["broken"], 0) << exit[0];
    EXPECT_EQ(health["scans"]["incomplete"], 1) << exit[0];
    EXPECT_EQ(health["packets"]["lost"], 0) << exit[0];
    EXPECT_EQ(health["packets"]["clock_jumps"], 0) << exit[0];
    EXPECT_EQ(health["packets"]["dropped"], 0) << exit[0];
  }
}

TEST_F(RuntimeCli, ReplayWritesTheTumPoseFile) {
  const fs::path tum = ishot::test::temp_dir() / "poses.tum";
  const CommandResult r =
      run_ishot("replay " + map_.map_args() + " --mount " + mount(kScans[0]).string() + " " +
                scan(kScans[0]).string() + " --pose-file " + tum.string() + " --no-health");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string text = read_text(tum);
  std::stringstream in(text);
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  ASSERT_EQ(v.size(), 8u) << text;  // t x y z qx qy qz qw, one localized scan
  const std::vector<double> pose = pose_of(lines_with(r.out, kPoseLine)[0]);
  ASSERT_EQ(pose.size(), 7u);
  for (std::size_t i = 0; i < 7; ++i)
    EXPECT_NEAR(v[i + 1], pose[i], 1e-6 * (1 + std::abs(pose[i])));
  EXPECT_EQ(lines_with(r.out, kRunningLine).size(), 0u) << "--no-health";
}

TEST_F(RuntimeCli, ReplaySendsThePoseDatagramAndWritesTheCsv) {
  const fs::path dir = ishot::test::temp_dir();
  ishot::driver::UdpSourceConfig listen;
  listen.bind_address = "127.0.0.1";
  listen.port = 0;
  ishot::driver::UdpSource receiver(listen);
  // The mount is found beside the recording (scan_000.mount.yaml or mount.yaml), as in localize.
  std::ofstream(dir / "vehicle.yaml")
      << "format: ishot-vehicle\nversion: 1\nmap: {db: " << map_.db.string()
      << ", model: " << map_.model.string() << ", intensity: " << map_.intensity.string()
      << ", mount: " << mount(kScans[2]).string()
      << "}\noutputs: {udp: \"127.0.0.1:" << receiver.port()
      << "\", pose_file: poses.csv, health_period_s: 0}\nlocalize: {time_budget_ms: 0}\n";
  const CommandResult r = run_ishot("replay " + scan(kScans[2]).string() + " --config " +
                                    (dir / "vehicle.yaml").string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::vector<std::string> poses = lines_with(r.out, kPoseLine);
  ASSERT_EQ(poses.size(), 1u) << r.out;
  const auto datagram = receiver.receive(2 * 1'000'000'000LL);
  ASSERT_TRUE(datagram.has_value()) << "no pose datagram";
  EXPECT_EQ(std::string(datagram->payload.begin(), datagram->payload.end()), poses[0]);
  // CSV: header + one row with the same pose (9 significant digits).
  std::stringstream csv(read_text(dir / "poses.csv"));
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  EXPECT_EQ(header, "scan,t_end_s,success,x,y,z,qx,qy,qz,qw,place_id,probability,latency_ms");
  std::vector<double> cells;
  std::stringstream fields(row);
  for (std::string f; std::getline(fields, f, ',');)
    cells.push_back(std::strtod(f.c_str(), nullptr));
  ASSERT_EQ(cells.size(), 13u) << row;
  EXPECT_EQ(cells[2], 1.0);
  const std::vector<double> pose = pose_of(poses[0]);
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_NEAR(cells[3 + i], pose[i], 1e-6 * (1 + std::abs(pose[i])));
  }
}

TEST_F(RuntimeCli, BadInputExitsTwoWithAMessage) {
  const fs::path dir = ishot::test::temp_dir();
  const std::string map = map_.map_args() + " --mount " + mount(kScans[0]).string();
  CommandResult r = run_ishot("replay " + map + " " + (dir / "missing.pcap").string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("missing.pcap"), std::string::npos) << r.out;

  std::ofstream(dir / "garbage.pcap") << "this is not a capture file at all";
  r = run_ishot("replay " + map + " " + (dir / "garbage.pcap").string());
  EXPECT_EQ(r.exit_code, 2) << r.out;

  std::ofstream(dir / "vehicle.yaml")
      << "format: ishot-vehicle\nversion: 1\nmap: {db: " << map_.db.string()
      << ", mount: " << mount(kScans[0]).string() << "}\nlocalize: {xii: 0.2}\n";
  r = run_ishot("run --config " + (dir / "vehicle.yaml").string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("xii"), std::string::npos) << r.out;

  r = run_ishot("replay " + scan(kScans[0]).string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("--config"), std::string::npos) << r.out;

  // A recording cut in the middle of a record: the replay ends there, says so, localizes
  // nothing (the scan is incomplete) and exits cleanly.
  const std::string bytes = read_text(scan(kScans[0]));
  std::ofstream(dir / "cut.pcap", std::ios::binary) << bytes.substr(0, bytes.size() / 3 + 7);
  r = run_ishot("replay " + map + " " + (dir / "cut.pcap").string());
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("cut short"), std::string::npos) << r.out;
  EXPECT_EQ(lines_with(r.out, kPoseLine).size(), 0u) << r.out;
}

// Starts `ishot <args>` with stdout and stderr into files; returns its pid.
pid_t spawn_ishot(const std::string& args, const fs::path& out, const fs::path& err) {
  const std::string command = "exec " + ishot::test::ishot_binary().string() + " " + args + " > " +
                              out.string() + " 2> " + err.string();
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  pid_t pid = -1;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char* const*>(argv), environ) !=
      0) {
    return -1;
  }
  return pid;
}

TEST_F(RuntimeCli, LiveRunOnLoopbackMatchesTheOfflinePoses) {
  const fs::path dir = ishot::test::temp_dir();
  // Ports of this process (ctest runs cases in parallel); the run and stream agree on them.
  const int base = 30000 + static_cast<int>(::getpid() % 10000) * 3;
  const std::string lidar = std::to_string(base), encoder = std::to_string(base + 1),
                    position = std::to_string(base + 2);
  // gator and occlusion are scans of the same vehicle (its mount.yaml differs only in the
  // recording's encoder clock offset, ~70 us: < 1 mm here).
  std::ofstream(dir / "vehicle.yaml")
      << "format: ishot-vehicle\nversion: 1\nmap: {db: " << map_.db.string()
      << ", model: " << map_.model.string() << ", intensity: " << map_.intensity.string()
      << ", mount: " << mount(kScans[0]).string() << "}\nsensor: {bind_address: 127.0.0.1, "
      << "lidar_port: " << lidar << ", encoder_port: " << encoder
      << "}\nlocalize: {time_budget_ms: 0}\n";  // as map_args(): the poses are compared
  const pid_t run = spawn_ishot("run --config " + (dir / "vehicle.yaml").string(), dir / "run.out",
                                dir / "run.err");
  ASSERT_GT(run, 0);
  // Listening within 20 s (the map is memory-mapped: well under a second here).
  for (int i = 0; i < 200 && read_text(dir / "run.err").find("listening") == std::string::npos;
       ++i) {
    usleep(100'000);
  }
  ASSERT_NE(read_text(dir / "run.err").find("listening"), std::string::npos)
      << read_text(dir / "run.err");
  const CommandResult stream = run_ishot(
      "stream " + scan(kScans[0]).string() + " " + scan(kScans[1]).string() + " --lidar-port " +
      lidar + " --encoder-port " + encoder + " --position-port " + position);
  EXPECT_EQ(stream.exit_code, 0) << stream.out;
  // Both scans' localizations, then the stop. Not a fixed wait: under ThreadSanitizer the first
  // scan's live localization once took 8.2 s, and a stop while it runs drops the queued second
  // scan (dropped_at_stop): a 1.5 s wait failed that way in CI.
  for (int i = 0; i < 1200 && lines_with(read_text(dir / "run.out"), kPoseLine).size() < 2; ++i) {
    usleep(100'000);  // up to 120 s
  }
  ASSERT_EQ(::kill(run, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(run, &status, 0), run);
  const std::string out = read_text(dir / "run.out"), err = read_text(dir / "run.err");
  ASSERT_TRUE(WIFEXITED(status)) << err;
  EXPECT_EQ(WEXITSTATUS(status), 0) << err;

  const std::vector<std::string> poses = lines_with(out, kPoseLine);
  ASSERT_EQ(poses.size(), 2u) << out << err;
  for (std::size_t k = 0; k < 2; ++k) {
    SCOPED_TRACE(kScans[k].set);
    const CommandResult offline =
        run_ishot("localize " + map_.map_args() + " --mount " + mount(kScans[0]).string() + " " +
                  scan(kScans[k]).string() + " --json");
    ASSERT_EQ(offline.exit_code, 0) << offline.out;
    EXPECT_EQ(nlohmann::json::parse(poses[k])["success"], true);
    // Not the place id: places overlap, and a neighbour of the offline one may win the vote.
    const std::vector<double> live = pose_of(poses[k]);
    const std::vector<double> ref =
        nlohmann::json::parse(offline.out)["pose"].get<std::vector<double>>();
    ASSERT_EQ(live.size(), 7u);
    ASSERT_EQ(ref.size(), 7u);
    // Live the LiDAR clock is anchored on the first packet's receive stamp, the encoder's on
    // the stream's scheduled send instants, so the two differ by how late the sender woke for
    // that packet: tens of us on a quiet machine (< 1 mm at the mount's 3.1 rad/s), but each
    // ms is 0.18 deg of mount angle, and under ThreadSanitizer the sender wakes ms late. That
    // changes which keypoints vote first, so live may verify a neighbouring place and ICP
    // settle a little away from the offline pose on the tiny map's sparse places (measured
    // 0.6 to 5.4 cm quiet; 0.53 deg under TSan). Both must be right, by the accuracy
    // bar against the ground truth, and agree with each other to 15 cm / 1 deg.
    const std::vector<double> truth = ground_truth(kScans[k]);
    ASSERT_EQ(truth.size(), 7u);
    EXPECT_LT(distance_m(ref, truth), 0.2);
    EXPECT_LT(angle_deg(ref, truth), 1.0);
    EXPECT_LT(distance_m(live, truth), 0.2);
    EXPECT_LT(angle_deg(live, truth), 1.0);
    EXPECT_LT(distance_m(live, ref), 0.15);
    EXPECT_LT(angle_deg(live, ref), 1.0);
  }
  const std::vector<std::string> exit = lines_with(err, kExitLine);
  ASSERT_EQ(exit.size(), 1u) << err;
  // Nothing lost on the way (the pause between the recordings is a clock jump, not loss).
  const nlohmann::json health = nlohmann::json::parse(exit[0]);
  for (const char* counter : {"malformed", "reordered", "duplicates", "lost", "dropped"}) {
    EXPECT_EQ(health["packets"][counter], 0) << counter << ": " << exit[0];
  }
  EXPECT_EQ(health["packets"]["clock_jumps"], 1) << exit[0];
  EXPECT_EQ(health["scans"]["complete"], 2) << exit[0];
  EXPECT_EQ(health["scans"]["broken"], 1) << exit[0];
  EXPECT_EQ(health["scans"]["superseded"], 0) << exit[0];
  EXPECT_NE(err.find("signal 2: stopping"), std::string::npos) << err;
}

}  // namespace
