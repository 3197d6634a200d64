#pragma once
// Synthetic place databases and byte-level helpers for the place database tests. The layout
// constants are the documented ones (docs/place-db.md), written out here independently of the
// implementation so that a change of the format shows up as a test failure.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "localizer/place_db/place_db.hpp"

namespace ishot::test {

namespace fs = std::filesystem;
using localizer::DescriptorBlock;
using localizer::FeatureStatus;
using localizer::PlaceDb;
using localizer::PlaceDbView;

// docs/place-db.md
inline constexpr std::size_t kHeaderBytes = 64, kEntryBytes = 64;
inline constexpr std::size_t kHeaderCrcAt = 60, kTableCrcAt = 40, kSectionCountAt = 16;
inline constexpr std::size_t kEntryOffsetAt = 24, kEntrySizeAt = 32, kEntryCountAt = 40,
                             kEntryCrcAt = 48;

struct SectionRow {
  std::string name;
  uint32_t type = 0, width = 0;
  uint64_t offset = 0, size = 0, count = 0;
  uint32_t crc = 0;
};

template <class T>
T get(const std::vector<char>& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}
template <class T>
void put(std::vector<char>& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof(T));
}

inline std::vector<SectionRow> section_table(const std::vector<char>& b) {
  std::vector<SectionRow> rows;
  const auto n = get<uint32_t>(b, kSectionCountAt);
  for (uint32_t i = 0; i < n; ++i) {
    const std::size_t e = kHeaderBytes + i * kEntryBytes;
    SectionRow r;
    r.name.assign(b.data() + e, strnlen(b.data() + e, 16));
    r.type = get<uint32_t>(b, e + 16);
    r.width = get<uint32_t>(b, e + 20);
    r.offset = get<uint64_t>(b, e + kEntryOffsetAt);
    r.size = get<uint64_t>(b, e + kEntrySizeAt);
    r.count = get<uint64_t>(b, e + kEntryCountAt);
    r.crc = get<uint32_t>(b, e + kEntryCrcAt);
    rows.push_back(r);
  }
  return rows;
}

inline uint32_t crc_of(const std::vector<char>& b, std::size_t at, std::size_t size) {
  return localizer::crc32c({reinterpret_cast<const std::byte*>(b.data()) + at, size});
}

// Recomputes every section CRC, then the table's, then the header's: a file whose content was
// edited on purpose, so that only the reader's structural checks can refuse it.
inline void refresh_checksums(std::vector<char>& b) {
  const auto n = get<uint32_t>(b, kSectionCountAt);
  for (uint32_t i = 0; i < n; ++i) {
    const std::size_t e = kHeaderBytes + i * kEntryBytes;
    put(b, e + kEntryCrcAt,
        crc_of(b, get<uint64_t>(b, e + kEntryOffsetAt), get<uint64_t>(b, e + kEntrySizeAt)));
  }
  put(b, kTableCrcAt, crc_of(b, kHeaderBytes, n * kEntryBytes));
  put(b, kHeaderCrcAt, crc_of(b, 0, kHeaderCrcAt));
}

inline const SectionRow& section_named(const std::vector<SectionRow>& rows,
                                       const std::string& name) {
  for (const SectionRow& r : rows) {
    if (r.name == name) return r;
  }
  throw std::runtime_error("no section " + name);
}

inline std::vector<char> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
inline void write_bytes(const fs::path& path, const std::vector<char>& b, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(b.data(), static_cast<std::streamsize>(size));
}

// `places` places with 0..max_keypoints keypoints and 0..max_voxels voxels each (some empty), two
// descriptor sections with the real names and dims, every status value, floats with awkward bit
// patterns (-0, denormals, extremes) so that bit-exactness is really tested.
inline PlaceDb make_db(std::size_t places, uint32_t seed, int max_keypoints = 12,
                       int max_voxels = 40, int ishot_dims = localizer::kIshotDims,
                       int shot_dims = localizer::kShotDims) {
  std::mt19937 rng(seed);
  auto next = [&] { return static_cast<uint32_t>(rng()); };
  std::uniform_real_distribution<float> coord(-500.0f, 500.0f);
  const float awkward[] = {-0.0f, std::numeric_limits<float>::denorm_min(),
                           std::numeric_limits<float>::max(), std::numeric_limits<float>::lowest(),
                           1e-30f};
  auto value = [&] {
    const uint32_t pick = next() % 16;
    return pick < 5 ? awkward[pick] : coord(rng);
  };
  PlaceDb db;
  db.metadata = {{"format", "test"},
                 {"leaf_size_m", "0.4"},
                 {"source.recording", "synthetic seed " + std::to_string(seed)},
                 {"empty", ""}};
  db.add_descriptor_section("ishot", ishot_dims);
  db.add_descriptor_section("shot", shot_dims);
  for (std::size_t p = 0; p < places; ++p) {
    const int voxels = (p % 5 == 3) ? 0 : static_cast<int>(next() % (max_voxels + 1));
    const int keypoints =
        voxels == 0 ? 0 : static_cast<int>(next() % static_cast<uint32_t>(max_keypoints + 1));
    localizer::Cloud cloud;
    localizer::Normals normals;
    normals.resize(static_cast<std::size_t>(voxels));
    for (int v = 0; v < voxels; ++v) {
      cloud.push_back(value(), value(), value(), static_cast<float>(next() % 256));
      normals.nx[v] = value();
      normals.ny[v] = value();
      normals.nz[v] = value();
    }
    localizer::Keypoints kps;
    for (int k = 0; k < keypoints; ++k) kps.push_back(next() % static_cast<uint32_t>(voxels));
    DescriptorBlock ishot(kps.size(), ishot_dims), shot(kps.size(), shot_dims);
    for (DescriptorBlock* b : {&ishot, &shot}) {
      for (std::size_t r = 0; r < kps.size(); ++r) {
        b->status(r) = static_cast<FeatureStatus>(r % 5 == 4 ? next() % 4 : 0);
        if (b->status(r) != FeatureStatus::kOk) continue;
        for (float& x : b->row(r)) x = value();
      }
    }
    const DescriptorBlock* blocks[] = {&ishot, &shot};
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.1 * static_cast<double>(p) + 0.3,
                                   Eigen::Vector3d(0.2, -0.5, 1.0).normalized())
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(coord(rng), coord(rng), 1e-17 * static_cast<double>(p));
    db.add_place(static_cast<uint32_t>(2 * p + 1), static_cast<int64_t>(p) * 1'700'000'000 - 5, T,
                 cloud, normals, kps, blocks);
  }
  return db;
}

template <class T>
void expect_bit_equal(std::span<const T> a, std::span<const T> b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  if (a.empty()) return;  // memcmp of null pointers is undefined, even for 0 bytes
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size_bytes()), 0) << what << " differs";
}

inline void expect_same(const PlaceDbView& a, const PlaceDbView& b) {
  ASSERT_EQ(a.metadata.size(), b.metadata.size());
  for (std::size_t i = 0; i < a.metadata.size(); ++i) EXPECT_EQ(a.metadata[i], b.metadata[i]);
  expect_bit_equal(a.place_id, b.place_id, "place_id");
  expect_bit_equal(a.place_center_t_ns, b.place_center_t_ns, "place_center_t_ns");
  expect_bit_equal(a.place_pose, b.place_pose, "place_pose");
  expect_bit_equal(a.place_keypoints, b.place_keypoints, "place_keypoints");
  expect_bit_equal(a.place_voxels, b.place_voxels, "place_voxels");
  expect_bit_equal(a.keypoint_place, b.keypoint_place, "keypoint_place");
  expect_bit_equal(a.keypoint_x, b.keypoint_x, "keypoint_x");
  expect_bit_equal(a.keypoint_y, b.keypoint_y, "keypoint_y");
  expect_bit_equal(a.keypoint_z, b.keypoint_z, "keypoint_z");
  expect_bit_equal(a.keypoint_voxel, b.keypoint_voxel, "keypoint_voxel");
  expect_bit_equal(a.voxel_x, b.voxel_x, "voxel_x");
  expect_bit_equal(a.voxel_y, b.voxel_y, "voxel_y");
  expect_bit_equal(a.voxel_z, b.voxel_z, "voxel_z");
  expect_bit_equal(a.voxel_intensity, b.voxel_intensity, "voxel_intensity");
  expect_bit_equal(a.voxel_nx, b.voxel_nx, "voxel_nx");
  expect_bit_equal(a.voxel_ny, b.voxel_ny, "voxel_ny");
  expect_bit_equal(a.voxel_nz, b.voxel_nz, "voxel_nz");
  ASSERT_EQ(a.descriptors.size(), b.descriptors.size());
  for (std::size_t d = 0; d < a.descriptors.size(); ++d) {
    EXPECT_EQ(a.descriptors[d].name, b.descriptors[d].name);
    EXPECT_EQ(a.descriptors[d].dims, b.descriptors[d].dims);
    expect_bit_equal(a.descriptors[d].values, b.descriptors[d].values, "descriptor values");
    expect_bit_equal(a.descriptors[d].status, b.descriptors[d].status, "descriptor status");
  }
}

}  // namespace ishot::test
