// `ishot db-info` as a user runs it (the real binary): counts of a written database, JSON, and
// exit code 2 with the damaged section named for a corrupted or truncated one.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

#include "tests/localizer/place_db/place_db_support.hpp"
#include "tests/support/run_ishot.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace ishot::test;  // NOLINT: test helpers

class DbInfoCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(ishot_binary())) GTEST_SKIP() << "no ishot binary at " << ishot_binary();
    path_ = temp_dir() / "map.ishotdb";
    db_ = make_db(7, 5, 12, 40, 64, 16);
    write_place_db(db_, path_);
  }
  fs::path path_;
  PlaceDb db_;
};

std::size_t ok_rows(const ishot::localizer::PlaceDbDescriptors& d) {
  std::size_t n = 0;
  for (const uint8_t s : d.status) n += s == 0;
  return n;
}

TEST_F(DbInfoCli, PrintsTheCounts) {
  const CommandResult r = run_ishot("db-info --sections " + path_.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string K = std::to_string(db_.keypoint_place.size());
  EXPECT_NE(r.out.find("places           7\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("keypoints        " + K + " "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("voxels           " + std::to_string(db_.voxel_x.size()) + "\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("ishot       64 dims, " + K + " rows, " +
                       std::to_string(ok_rows(db_.descriptors[0])) + " ok"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("shot        16 dims, " + K + " rows"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(std::to_string(fs::file_size(path_)) + " bytes"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("ok: 22 sections verified"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("source.recording = synthetic seed 5"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("vx.intensity"), std::string::npos) << r.out;  // the section table
}

TEST_F(DbInfoCli, JsonHasTheCounts) {
  const CommandResult r = run_ishot("db-info --json " + path_.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["file"], path_.string());
  EXPECT_EQ(j["places"], 7) << r.out;
  EXPECT_EQ(j["keypoints"], db_.keypoint_place.size()) << r.out;
  EXPECT_EQ(j["voxels"], db_.voxel_x.size()) << r.out;
  const nlohmann::json& shot = j["descriptors"][1];
  EXPECT_EQ(shot["name"], "shot") << r.out;
  EXPECT_EQ(shot["dims"], 16) << r.out;
  EXPECT_EQ(shot["rows"], db_.keypoint_place.size()) << r.out;
  EXPECT_EQ(shot["ok_rows"], ok_rows(db_.descriptors[1])) << r.out;
  EXPECT_EQ(j["metadata"]["leaf_size_m"], "0.4") << r.out;
  EXPECT_EQ(j["checksums"], "ok") << r.out;
}

TEST_F(DbInfoCli, DamagedFileExitsTwoNamingTheSection) {
  std::vector<char> b = read_bytes(path_);
  const std::vector<SectionRow> table = section_table(b);
  const SectionRow& nx = section_named(table, "vx.nx");
  b[nx.offset + 5] = static_cast<char>(b[nx.offset + 5] ^ 4);
  const fs::path flipped = path_.parent_path() / "flipped.ishotdb";
  write_bytes(flipped, b, b.size());
  CommandResult r = run_ishot("db-info " + flipped.string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("section 'vx.nx': checksum mismatch"), std::string::npos) << r.out;

  const SectionRow& shot = section_named(table, "desc:shot");
  const fs::path cut = path_.parent_path() / "cut.ishotdb";
  write_bytes(cut, read_bytes(path_), static_cast<std::size_t>(shot.offset + 10));
  r = run_ishot("db-info --json " + cut.string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("section 'desc:shot': truncated"), std::string::npos) << r.out;

  r = run_ishot("db-info " + (path_.parent_path() / "none.ishotdb").string());
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("cannot open"), std::string::npos) << r.out;
}

}  // namespace
