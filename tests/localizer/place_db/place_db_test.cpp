// The place database file: round trip (bit-exact, copied and mapped), the documented layout,
// truncation and bit flips refused naming the damaged section, version/magic checks, and
// inconsistent counts or spans refused by the writer and by both readers.
#include <gtest/gtest.h>

#include <array>
#include <functional>
#include <set>
#include <string>

#include "localizer/place_db/place_db.hpp"
#include "tests/localizer/place_db/place_db_support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace ishot::test;  // NOLINT: test helpers
using ishot::localizer::crc32c;
using ishot::localizer::MappedPlaceDb;
using ishot::localizer::PlaceDbError;
using ishot::localizer::PlaceDbReadOptions;
using ishot::localizer::read_place_db;
using ishot::localizer::write_place_db;

// Both readers on `path`: the error each throws (section, message), or "" for no error.
struct Outcome {
  std::string section, message;
  bool ok = false;
};
Outcome try_copy(const fs::path& path, PlaceDbReadOptions options = {}) {
  try {
    (void)read_place_db(path, options);
    return {"", "", true};
  } catch (const PlaceDbError& e) {
    return {e.section(), e.what(), false};
  }
}
Outcome try_map(const fs::path& path, PlaceDbReadOptions options = {}) {
  try {
    const MappedPlaceDb db(path, options);
    return {"", "", true};
  } catch (const PlaceDbError& e) {
    return {e.section(), e.what(), false};
  }
}

void expect_refused(const fs::path& path, const std::string& section, const std::string& what,
                    const std::string& context, PlaceDbReadOptions options = {}) {
  for (const Outcome& o : {try_copy(path, options), try_map(path, options)}) {
    ASSERT_FALSE(o.ok) << context << ": accepted";
    EXPECT_EQ(o.section, section) << context << ": " << o.message;
    EXPECT_NE(o.message.find(what), std::string::npos) << context << ": " << o.message;
    EXPECT_NE(o.message.find(path.string()), std::string::npos) << o.message;
  }
}

// Plain bitwise CRC-32C (RFC 3720 polynomial), the reference for the table/SSE4.2 one.
uint32_t reference_crc32c(const std::vector<char>& b) {
  uint32_t c = 0xFFFFFFFFu;
  for (const char ch : b) {
    c ^= static_cast<uint8_t>(ch);
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
  }
  return ~c;
}

uint32_t crc_of_string(const std::string& s) {
  return crc32c({reinterpret_cast<const std::byte*>(s.data()), s.size()});
}

TEST(Crc32c, KnownVectorsAndReference) {
  EXPECT_EQ(crc_of_string("123456789"), 0xE3069283u);
  EXPECT_EQ(crc_of_string(std::string(32, '\0')), 0x8A9136AAu);  // RFC 3720 B.4
  EXPECT_EQ(crc_of_string(std::string(32, '\xFF')), 0x62A8AB43u);
  EXPECT_EQ(crc_of_string(""), 0u);
  std::mt19937 rng(7);
  for (std::size_t n : {1u, 7u, 8u, 9u, 63u, 64u, 1000u, 4099u}) {
    std::vector<char> b(n);
    for (char& c : b) c = static_cast<char>(rng());
    const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(b.data()), n);
    EXPECT_EQ(crc32c(bytes), reference_crc32c(b)) << n;
    // Continuing a running CRC equals one pass.
    EXPECT_EQ(crc32c(bytes.subspan(n / 3), crc32c(bytes.first(n / 3))), crc32c(bytes)) << n;
  }
}

class PlaceDbFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir();
    path_ = dir_ / "map.ishotdb";
    db_ = make_db(9, 42);
    write_place_db(db_, path_);
    bytes_ = read_bytes(path_);
    table_ = section_table(bytes_);
  }
  fs::path damaged(const std::string& name) const { return dir_ / (name + ".ishotdb"); }

  fs::path dir_, path_;
  PlaceDb db_;
  std::vector<char> bytes_;
  std::vector<SectionRow> table_;
};

TEST_F(PlaceDbFile, RoundTripIsBitExactForBothReaders) {
  ASSERT_GT(db_.keypoint_place.size(), 10u);
  ASSERT_GT(db_.voxel_x.size(), 50u);
  const PlaceDb copy = read_place_db(path_);
  expect_same(copy.view(), db_.view());
  const MappedPlaceDb mapped(path_);
  expect_same(mapped.view(), db_.view());
  expect_same(mapped.view(), copy.view());
  EXPECT_EQ(mapped.file_size(), bytes_.size());
  EXPECT_EQ(mapped.format_version(), 1u);

  const PlaceDbView& v = mapped.view();
  ASSERT_EQ(v.place_count(), 9u);
  for (std::size_t p = 0; p < v.place_count(); ++p) {
    EXPECT_EQ(v.place_id[p], 2 * p + 1);
    // The pose is stored as [R | t]: the isometry comes back exactly.
    const Eigen::Isometry3d T = v.T_world_base(p);
    const Eigen::Isometry3d T0 = db_.view().T_world_base(p);
    EXPECT_TRUE((T.matrix().array() == T0.matrix().array()).all()) << p;
    EXPECT_EQ(T.matrix()(3, 3), 1.0);
  }
  const auto* ishot = v.find_descriptors("ishot");
  const auto* shot = v.find_descriptors("shot");
  ASSERT_NE(ishot, nullptr);
  ASSERT_NE(shot, nullptr);
  EXPECT_EQ(v.find_descriptors("fpfh"), nullptr);
  EXPECT_EQ(ishot->dims, 1344);
  EXPECT_EQ(shot->dims, 352);
  EXPECT_EQ(ishot->rows(), v.keypoint_count());
  EXPECT_LT(ishot->count_ok(), ishot->rows());  // some non-ok statuses survived
  EXPECT_GT(ishot->count_ok(), 0u);
  // Mapped arrays are used in place: aligned for their type.
  EXPECT_EQ(reinterpret_cast<uintptr_t>(v.place_pose.data()) % alignof(double), 0u);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(ishot->values.data()) % 64, 0u);
}

TEST_F(PlaceDbFile, LayoutIsTheDocumentedOne) {
  EXPECT_EQ(std::string(bytes_.data(), 8), std::string("ISHOTDB\0", 8));
  EXPECT_EQ(get<uint32_t>(bytes_, 8), 1u);                               // version
  EXPECT_EQ(std::memcmp(bytes_.data() + 12, "\x04\x03\x02\x01", 4), 0);  // 0x01020304 LE
  EXPECT_EQ(get<uint32_t>(bytes_, 20), 64u);
  EXPECT_EQ(get<uint64_t>(bytes_, 24), 64u);
  EXPECT_EQ(get<uint64_t>(bytes_, 32), bytes_.size());
  EXPECT_EQ(get<uint32_t>(bytes_, kHeaderCrcAt), crc_of(bytes_, 0, 60));
  const std::vector<std::string> expected = {
      "meta",       "place.id",   "place.t_ns",   "place.pose", "place.kp", "place.vx",
      "kp.place",   "kp.x",       "kp.y",         "kp.z",       "kp.voxel", "vx.x",
      "vx.y",       "vx.z",       "vx.intensity", "vx.nx",      "vx.ny",    "vx.nz",
      "desc:ishot", "stat:ishot", "desc:shot",    "stat:shot"};
  ASSERT_EQ(table_.size(), expected.size());
  uint64_t end = kHeaderBytes + table_.size() * kEntryBytes;
  for (std::size_t i = 0; i < table_.size(); ++i) {
    const SectionRow& r = table_[i];
    EXPECT_EQ(r.name, expected[i]);
    EXPECT_EQ(r.offset % 64, 0u) << r.name;
    EXPECT_EQ(r.offset, (end + 63) / 64 * 64) << r.name;
    EXPECT_EQ(r.crc, crc_of(bytes_, r.offset, r.size)) << r.name;
    end = r.offset + r.size;
  }
  EXPECT_EQ(end, bytes_.size());
  const SectionRow& pose = section_named(table_, "place.pose");
  EXPECT_EQ(pose.type, 7u);  // f64
  EXPECT_EQ(pose.width, 12u);
  EXPECT_EQ(pose.count, 9u);
  const SectionRow& ishot = section_named(table_, "desc:ishot");
  EXPECT_EQ(ishot.type, 6u);  // f32
  EXPECT_EQ(ishot.width, 1344u);
  EXPECT_EQ(ishot.count, db_.keypoint_place.size());
  EXPECT_EQ(ishot.size, ishot.count * 1344 * 4);
  // The metadata is readable text.
  const SectionRow& meta = section_named(table_, "meta");
  EXPECT_EQ(std::string(bytes_.data() + meta.offset, meta.size),
            "format=test\nleaf_size_m=0.4\nsource.recording=synthetic seed 42\nempty=\n");
}

TEST(PlaceDbEmpty, ZeroPlacesRoundTrip) {
  const fs::path path = temp_dir() / "empty.ishotdb";
  const PlaceDb db = make_db(0, 1);
  write_place_db(db, path);
  const PlaceDb copy = read_place_db(path);
  expect_same(copy.view(), db.view());
  const MappedPlaceDb mapped(path);
  expect_same(mapped.view(), db.view());
  EXPECT_EQ(mapped.view().place_count(), 0u);
  ASSERT_EQ(mapped.view().descriptors.size(), 2u);
  EXPECT_EQ(mapped.view().descriptors[0].dims, 1344);  // dims survive with no rows
  EXPECT_EQ(mapped.view().descriptors[1].rows(), 0u);

  // Without metadata or descriptor sections at all.
  write_place_db(PlaceDb{}, path);
  EXPECT_EQ(read_place_db(path).place_id.size(), 0u);
  EXPECT_TRUE(MappedPlaceDb(path).view().descriptors.empty());
}

TEST_F(PlaceDbFile, TruncationNamesTheSectionThatIsCut) {
  const uint64_t table_end = kHeaderBytes + table_.size() * kEntryBytes;
  std::set<uint64_t> lengths = {0, 1, 8, 63, 64, 65, 100, table_end - 1, table_end};
  for (const SectionRow& r : table_) {
    for (const uint64_t at :
         {r.offset - 1, r.offset, r.offset + 1, r.offset + r.size / 2, r.offset + r.size - 1}) {
      if (at < bytes_.size()) lengths.insert(at);
    }
  }
  lengths.insert(bytes_.size() - 1);
  // The section a cut at `length` damages: header, table, or the first section not inside it.
  auto expected_section = [&](uint64_t length) -> std::string {
    if (length < kHeaderBytes) return "header";
    if (length < table_end) return "section table";
    for (const SectionRow& r : table_) {
      if (r.offset + r.size > length) return r.name;
    }
    return "";
  };
  std::set<std::string> named;
  const fs::path cut = damaged("cut");
  for (const uint64_t length : lengths) {
    write_bytes(cut, bytes_, length);
    const std::string section = expected_section(length);
    ASSERT_FALSE(section.empty()) << length;
    named.insert(section);
    expect_refused(cut, section, "truncated", "cut at " + std::to_string(length));
    // Structural checks do not depend on checksums.
    expect_refused(cut, section, "truncated", "cut at " + std::to_string(length) + " (no CRC)",
                   PlaceDbReadOptions{.verify_checksums = false});
  }
  // Every section was the victim of some cut.
  EXPECT_EQ(named.size(), table_.size() + 2);
}

TEST_F(PlaceDbFile, FlippedBitNamesTheSectionWithItsChecksums) {
  for (const SectionRow& r : table_) {
    if (r.size == 0) continue;
    for (const uint64_t at : {r.offset, r.offset + r.size / 2, r.offset + r.size - 1}) {
      std::vector<char> b = bytes_;
      b[at] = static_cast<char>(b[at] ^ (1 << (at % 8)));
      const fs::path path = damaged("flip");
      write_bytes(path, b, b.size());
      const uint32_t computed = crc_of(b, r.offset, r.size);
      char hex[2][16];
      std::snprintf(hex[0], sizeof(hex[0]), "0x%08X", r.crc);
      std::snprintf(hex[1], sizeof(hex[1]), "0x%08X", computed);
      const std::string context = r.name + " byte " + std::to_string(at);
      expect_refused(path, r.name, "checksum mismatch", context);
      expect_refused(path, r.name, std::string("stored CRC-32C ") + hex[0], context);
      expect_refused(path, r.name, std::string("computed ") + hex[1], context);
    }
  }
  // The header and the table have checksums of their own; padding must be zero.
  auto flip = [&](std::size_t at) {
    std::vector<char> b = bytes_;
    b[at] = static_cast<char>(b[at] ^ 0x10);
    const fs::path path = damaged("flip");
    write_bytes(path, b, b.size());
    return path;
  };
  expect_refused(flip(17), "header", "checksum mismatch", "header section count");
  expect_refused(flip(kHeaderBytes + 3 * kEntryBytes + kEntryCountAt), "section table",
                 "checksum mismatch", "table entry 3");
  const SectionRow& after_padding = table_[1];  // place.id follows the unaligned meta text
  ASSERT_GT(after_padding.offset, table_[0].offset + table_[0].size);
  expect_refused(flip(after_padding.offset - 1), after_padding.name, "padding", "padding");
}

TEST_F(PlaceDbFile, ChecksumsCanBeSkippedButBoundsCannot) {
  const SectionRow& x = section_named(table_, "vx.x");
  std::vector<char> b = bytes_;
  b[x.offset] = static_cast<char>(b[x.offset] ^ 1);
  write_bytes(damaged("flip"), b, b.size());
  const PlaceDbReadOptions skip{.verify_checksums = false};
  EXPECT_TRUE(try_copy(damaged("flip"), skip).ok);
  EXPECT_TRUE(try_map(damaged("flip"), skip).ok);
  // A flipped high bit in a voxel index is caught by the span checks, CRC or not.
  const SectionRow& kv = section_named(table_, "kp.voxel");
  b = bytes_;
  b[kv.offset + 3] = static_cast<char>(b[kv.offset + 3] ^ 0x40);
  write_bytes(damaged("flip"), b, b.size());
  expect_refused(damaged("flip"), "kp.voxel", "indexes voxel", "kp.voxel high bit", skip);
}

TEST_F(PlaceDbFile, WrongMagicVersionOrByteOrderIsRefused) {
  auto patched = [&](const std::function<void(std::vector<char>&)>& edit, bool refresh) {
    std::vector<char> b = bytes_;
    edit(b);
    if (refresh) refresh_checksums(b);
    const fs::path path = damaged("patched");
    write_bytes(path, b, b.size());
    return path;
  };
  expect_refused(patched([](auto& b) { b[0] = 'X'; }, true), "header", "bad magic", "magic");
  expect_refused(patched([](auto& b) { put<uint32_t>(b, 8, 2); }, true), "header",
                 "unknown format version 2 (this build reads version 1)", "version");
  expect_refused(patched([](auto& b) { put<uint32_t>(b, 8, 2); }, false), "header",
                 "checksum mismatch", "version without CRC update");
  expect_refused(patched([](auto& b) { put<uint32_t>(b, 12, 0x04030201u); }, true), "header",
                 "endianness marker", "byte order");
  expect_refused(patched([](auto& b) { put<uint64_t>(b, 32, b.size() + 64); }, true), "header",
                 "file size field", "file size");
  // Not a database at all.
  std::vector<char> text(500, 'a');
  write_bytes(damaged("text"), text, text.size());
  expect_refused(damaged("text"), "header", "bad magic", "text file");
  expect_refused(dir_ / "missing.ishotdb", "file", "cannot open", "missing file");
  // Trailing bytes are damage too (a concatenation, a failed overwrite).
  std::vector<char> longer = bytes_;
  longer.resize(bytes_.size() + 10, '\0');
  write_bytes(damaged("longer"), longer, longer.size());
  expect_refused(damaged("longer"), "file", "bytes after the last section", "trailing bytes");
}

// Edits one section's values, then fixes every checksum: only the span checks can refuse it.
class InconsistentFile : public PlaceDbFile {
 protected:
  fs::path edit(const std::string& section, uint64_t element_byte, uint64_t value,
                std::size_t width_bytes) {
    std::vector<char> b = bytes_;
    const SectionRow& r = section_named(table_, section);
    std::memcpy(b.data() + r.offset + element_byte, &value, width_bytes);
    refresh_checksums(b);
    const fs::path path = damaged("inconsistent");
    write_bytes(path, b, b.size());
    return path;
  }
  // A place with keypoints (and so voxels).
  std::size_t busy_place() const {
    for (std::size_t p = 0; p < db_.place_id.size(); ++p) {
      if (db_.place_keypoints[2 * p + 1] > 0 && p + 1 < db_.place_id.size()) return p;
    }
    return 0;
  }
};

TEST_F(InconsistentFile, SpansAndCountsAreCheckedAgainstEachOther) {
  const std::size_t p = busy_place();
  ASSERT_GT(db_.place_keypoints[2 * p + 1], 0u);
  const uint64_t kp_count = db_.place_keypoints[2 * p + 1];
  const uint64_t vx_count = db_.place_voxels[2 * p + 1];
  // Keypoint span one longer / shifted: does not tile.
  expect_refused(edit("place.kp", 16 * p + 8, kp_count + 1, 8), "place.kp", "claims keypoints",
                 "kp count + 1");
  expect_refused(edit("place.kp", 16 * p, db_.place_keypoints[2 * p] + 1, 8), "place.kp",
                 "expected first", "kp first + 1");
  // A huge count must not overflow the tiling sum.
  expect_refused(edit("place.vx", 16 * p + 8, ~uint64_t{0}, 8), "place.vx", "claims voxels",
                 "vx count = 2^64 - 1");
  expect_refused(edit("place.vx", 16 * p + 8, vx_count - 1, 8), "place.vx", "claims voxels",
                 "vx count - 1");
  // A keypoint naming another place, or a voxel beyond its place.
  const uint64_t k = db_.place_keypoints[2 * p];
  expect_refused(edit("kp.place", 4 * k, db_.place_id[p] + 1, 4), "kp.place", "names place",
                 "kp.place");
  expect_refused(edit("kp.voxel", 4 * k, vx_count, 4), "kp.voxel", "indexes voxel", "kp.voxel");
  // Unknown status byte.
  expect_refused(edit("stat:shot", k, 9, 1), "stat:shot", "unknown status 9", "status");
  // Place ids not increasing.
  expect_refused(edit("place.id", 4 * (p + 1), db_.place_id[p], 4), "place.id",
                 "strictly increasing", "place.id");
  // A non-finite pose.
  expect_refused(edit("place.pose", 96 * p, 0x7FF0000000000000ull, 8), "place.pose", "non-finite",
                 "pose inf");
}

TEST_F(InconsistentFile, TableEntriesAreCheckedAgainstEachOther) {
  auto edit_entry = [&](std::size_t entry, std::size_t field, uint64_t value, std::size_t bytes) {
    std::vector<char> b = bytes_;
    std::memcpy(b.data() + kHeaderBytes + entry * kEntryBytes + field, &value, bytes);
    refresh_checksums(b);
    const fs::path path = damaged("table");
    write_bytes(path, b, b.size());
    return path;
  };
  auto index_of = [&](const std::string& name) {
    for (std::size_t i = 0; i < table_.size(); ++i) {
      if (table_[i].name == name) return i;
    }
    return table_.size();
  };
  const std::size_t vy = index_of("vx.y");
  // count and size changed together (still self-consistent): the count check catches it.
  {
    std::vector<char> b = bytes_;
    const std::size_t e = kHeaderBytes + vy * kEntryBytes;
    put<uint64_t>(b, e + kEntryCountAt, table_[vy].count - 1);
    put<uint64_t>(b, e + kEntrySizeAt, table_[vy].size - 4);
    refresh_checksums(b);
    write_bytes(damaged("table"), b, b.size());
    expect_refused(damaged("table"), "vx.y", "expected", "vx.y count - 1");
  }
  expect_refused(edit_entry(vy, kEntrySizeAt, table_[vy].size + 4, 8), "vx.y", "does not hold",
                 "size != count x width");
  expect_refused(edit_entry(vy, kEntryOffsetAt, table_[vy].offset + 64, 8), "vx.y", "offset",
                 "offset moved");
  expect_refused(edit_entry(vy, 16, 99, 4), "vx.y", "unknown element type 99", "type");
  expect_refused(edit_entry(vy, 20, 2, 4), "vx.y", "does not hold", "width");
  expect_refused(edit_entry(index_of("stat:shot"), 0, 0x78, 1), "desc:shot",
                 "no matching section 'stat:shot'", "renamed status section");
  expect_refused(edit_entry(index_of("vx.nz"), 3, 0x78, 1), "vx.nz", "missing", "renamed vx.nz");
  expect_refused(edit_entry(vy, 3, 0x78, 1), "section table", "twice",
                 "duplicate name");  // vx.y -> vx.x
  std::vector<char> b = bytes_;
  put<uint32_t>(b, kSectionCountAt, 100000);
  put(b, kHeaderCrcAt, crc_of(b, 0, kHeaderCrcAt));  // the table is not there to refresh
  write_bytes(damaged("many"), b, b.size());
  expect_refused(damaged("many"), "header", "limit", "section count");
}

TEST(PlaceDbWriter, RefusesInconsistentModels) {
  const fs::path path = temp_dir() / "bad.ishotdb";
  auto refused = [&](const std::function<void(PlaceDb&)>& edit, const std::string& section) {
    PlaceDb db = make_db(6, 3, 12, 40, 16, 8);
    edit(db);
    try {
      write_place_db(db, path);
      ADD_FAILURE() << section << ": written";
    } catch (const PlaceDbError& e) {
      EXPECT_EQ(e.section(), section) << e.what();
    }
    EXPECT_FALSE(fs::exists(path)) << section;  // nothing written, no temp file left
    for (const auto& entry : fs::directory_iterator(path.parent_path()))
      ADD_FAILURE() << "left behind: " << entry.path();
  };
  refused([](PlaceDb& db) { db.place_keypoints[1] += 1; }, "place.kp");
  refused([](PlaceDb& db) { db.place_voxels.pop_back(); }, "place.vx");
  refused([](PlaceDb& db) { db.keypoint_voxel[0] = 1000000; }, "kp.voxel");
  refused([](PlaceDb& db) { db.keypoint_x.pop_back(); }, "kp.x");
  refused([](PlaceDb& db) { db.voxel_nz.push_back(0.0f); }, "vx.nz");
  refused([](PlaceDb& db) { db.descriptors[1].status[0] = 4; }, "stat:shot");
  refused([](PlaceDb& db) { db.descriptors[0].values.pop_back(); }, "desc:ishot");
  refused([](PlaceDb& db) { db.descriptors[1].name = "ishot"; }, "desc:ishot");
  refused([](PlaceDb& db) { db.descriptors[1].name = "a-name-too-long"; }, "desc:a-name-too-long");
  refused([](PlaceDb& db) { db.metadata.emplace_back("a=b", "c"); }, "meta");
  refused([](PlaceDb& db) { db.metadata.emplace_back("key", "two\nlines"); }, "meta");
}

TEST(PlaceDbWriter, AddPlaceChecksItsInputs) {
  PlaceDb db;
  db.add_descriptor_section("shot", 4);
  EXPECT_THROW(db.add_descriptor_section("shot", 4), PlaceDbError);
  EXPECT_THROW(db.add_descriptor_section("Shot", 4), PlaceDbError);
  EXPECT_THROW(db.add_descriptor_section("x", 0), PlaceDbError);
  ishot::localizer::Cloud cloud;
  cloud.push_back(1, 2, 3, 4);
  cloud.push_back(5, 6, 7, 8);
  ishot::localizer::Normals normals;
  normals.resize(2);
  DescriptorBlock block(1, 4);
  const DescriptorBlock* blocks[] = {&block};
  db.add_place(3, 10, Eigen::Isometry3d::Identity(), cloud, normals, {1}, blocks);
  EXPECT_EQ(db.keypoint_x[0], 5.0f);  // the keypoint's position is its voxel's
  EXPECT_EQ(db.keypoint_voxel[0], 1u);
  EXPECT_THROW(db.add_place(3, 10, Eigen::Isometry3d::Identity(), cloud, normals, {1}, blocks),
               PlaceDbError);  // id not increasing
  EXPECT_THROW(db.add_place(4, 10, Eigen::Isometry3d::Identity(), cloud, normals, {2}, blocks),
               PlaceDbError);  // keypoint beyond the voxels
  EXPECT_THROW(db.add_place(4, 10, Eigen::Isometry3d::Identity(), cloud, normals, {0, 1}, blocks),
               PlaceDbError);  // block rows != keypoints
  EXPECT_THROW(db.add_place(4, 10, Eigen::Isometry3d::Identity(), cloud, normals, {0}, {}),
               PlaceDbError);  // no block for the declared section
  EXPECT_THROW(db.add_descriptor_section("late", 4), PlaceDbError);  // after keypoints exist
  EXPECT_EQ(db.place_id.size(), 1u);  // failed calls left the model unchanged
}

TEST(PlaceDbWriter, OverwriteIsAtomicReplacement) {
  const fs::path dir = temp_dir();
  const fs::path path = dir / "map.ishotdb";
  write_place_db(make_db(3, 1, 4, 10, 8, 4), path);
  const MappedPlaceDb old_view(path);  // a reader holding the old file keeps seeing it
  const PlaceDb second = make_db(5, 2, 4, 10, 8, 4);
  write_place_db(second, path, {.fsync = true});
  expect_same(read_place_db(path).view(), second.view());
  EXPECT_EQ(old_view.view().place_count(), 3u);
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1u);  // no temp file left
  try {
    write_place_db(second, dir / "no-such-folder" / "map.ishotdb");
    ADD_FAILURE() << "written into a missing folder";
  } catch (const PlaceDbError& e) {
    EXPECT_EQ(e.section(), "file");
    EXPECT_NE(std::string(e.what()).find("cannot create"), std::string::npos) << e.what();
  }
}

}  // namespace
