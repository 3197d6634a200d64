// The `ishot` executable as a user runs it: exit codes, --help, JSON and files written.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/support/run_ishot.hpp"
#include "tests/support/shared_data.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using ishot::test::CommandResult;
using ishot::test::ishot_binary;

CommandResult run(const std::string& args) { return ishot::test::run_ishot(args); }

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(ishot_binary()))
      GTEST_SKIP() << "no ishot binary at " << ishot_binary();
  }
};

TEST_F(Cli, HelpListsEverySubcommand) {
  const CommandResult r = run("--help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* cmd : {"info", "decode", "record"})
    EXPECT_NE(r.out.find(cmd), std::string::npos) << cmd;
  const CommandResult d = run("decode --help");
  EXPECT_EQ(d.exit_code, 0);
  EXPECT_NE(d.out.find("--format"), std::string::npos);
  EXPECT_NE(d.out.find("x forward, y left, z up"), std::string::npos);
}

TEST_F(Cli, InfoJsonOnTheRealVlp16Capture) {
  ISHOT_SHARED_FILE(pcap, "real/veloview-vlp16/vlp-16-test-90deg-1-50-frames.pcap");
  const CommandResult r = run("info --json " + pcap.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["packets"]["lidar"], 1902) << r.out;
  EXPECT_EQ(j["packets"]["position"], 367) << r.out;
  EXPECT_EQ(j["sensor_model"], "vlp16") << r.out;
  EXPECT_EQ(j["product_id_agrees"], false) << r.out;
  EXPECT_EQ(j["frames"], 52) << r.out;
  EXPECT_EQ(j["gaps"]["lost_packets"], 0) << r.out;
  EXPECT_NEAR(j["rpm"].get<double>(), 1199.4, 0.1) << r.out;
}

TEST_F(Cli, DecodeWritesOneFilePerRotation) {
  ISHOT_SHARED_FILE(pcap, "real/veloview-vlp16/vlp-16-test-90deg-1-50-frames.pcap");
  const auto dir = ishot::test::temp_dir();
  const CommandResult r =
      run("decode --json --out " + (dir / "csv").string() + " " + pcap.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  // VeloView's expectations for this file: 52 frames, 5736 points in frame 0, 274 in frame 51.
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"], 52) << r.out;
  ASSERT_EQ(j["points_per_frame"].size(), 52u) << r.out;
  EXPECT_EQ(j["points_per_frame"][0], 5736) << r.out;
  EXPECT_EQ(j["points_per_frame"][51], 274) << r.out;
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir / "csv"))
    files += e.path().extension() == ".csv";
  EXPECT_EQ(files, 52u);
  std::ifstream csv(dir / "csv" / "frame_000000.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "x,y,z,intensity,ring,azimuth_cdeg,t_ns,return");
  std::size_t lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_EQ(lines, 5736u);

  for (const char* format : {"pcd", "ply"}) {
    const auto out = dir / format;
    const CommandResult f = run(std::string("decode --format ") + format + " --out " +
                                out.string() + " " + pcap.string());
    ASSERT_EQ(f.exit_code, 0) << f.out;
    const auto frame0 = out / (std::string("frame_000000.") + format);
    std::ifstream in(frame0, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string end_marker = std::string(format) == "pcd" ? "DATA binary\n" : "end_header\n";
    const auto body = text.find(end_marker);
    ASSERT_NE(body, std::string::npos);
    EXPECT_EQ(text.size() - body - end_marker.size(), 5736u * 26u) << format;  // 26 bytes per point
  }
}

TEST_F(Cli, BadInputExitsWithAMessage) {
  const auto dir = ishot::test::temp_dir();
  const auto text = dir / "notes.pcap";
  std::ofstream(text) << "not a capture\n";
  const CommandResult r = run("info " + text.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("ishot: error:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("notes.pcap"), std::string::npos) << r.out;
  const CommandResult missing = run("decode " + (dir / "missing.pcap").string());
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.out.find("does not exist"), std::string::npos) << missing.out;
  ISHOT_SHARED_FILE(pcap, "real/veloview-vlp16/vlp-16-test-90deg-1-50-frames.pcap");
  const CommandResult model = run("info --model hdl64 " + pcap.string());
  EXPECT_NE(model.exit_code, 0);
  const CommandResult port = run("info --lidar-port 9999 " + pcap.string());
  EXPECT_EQ(port.exit_code, 1);
  EXPECT_NE(port.out.find("port 9999"), std::string::npos) << port.out;
}

}  // namespace
