// Paper-scale timing of the place database (not run by default: it writes ~1.4 GB). Run with
//   place_db_scale_test --gtest_also_run_disabled_tests [ISHOT_PLACE_DB_SCALE=0.1]
// 438 places, 150,000 keypoints with ISHOT (1344) + SHOT (352) rows (the paper's Sec. IV-B map),
// 30,000 voxels per place (a ~40 m, +-5 s place at 0.4 m; one KITTI scan alone has ~11,000).
// Prints write, copying read, mmap open with and without checksums, and one pass over the mapped
// ISHOT rows, each after evicting the file from the page cache (cold) and again warm.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>

#include "localizer/place_db/place_db.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using ishot::localizer::MappedPlaceDb;
using ishot::localizer::PlaceDb;

double seconds(const std::function<void()>& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Drops the file's clean pages from the page cache (no root needed), so the next read is cold.
void evict(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  ASSERT_GE(fd, 0);
  ::fdatasync(fd);
  EXPECT_EQ(::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED), 0);
  ::close(fd);
}

TEST(PlaceDbScale, DISABLED_PaperScaleReadAndMapTimes) {
  const char* env = std::getenv("ISHOT_PLACE_DB_SCALE");
  const double scale = env != nullptr ? std::atof(env) : 1.0;
  const auto places = static_cast<std::size_t>(438 * scale);
  const auto keypoints = static_cast<std::size_t>(150'000 * scale);
  const std::size_t voxels_per_place = 30'000;

  PlaceDb db;
  db.metadata = {{"synthetic", "paper scale x " + std::to_string(scale)}};
  uint32_t state = 12345;
  auto next = [&] {  // xorshift32: fast enough for 2e8 values
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return static_cast<float>(state >> 8) * (1.0f / 16777216.0f);
  };
  std::size_t total_voxels = places * voxels_per_place;
  for (auto* v : {&db.voxel_x, &db.voxel_y, &db.voxel_z, &db.voxel_intensity, &db.voxel_nx,
                  &db.voxel_ny, &db.voxel_nz}) {
    v->resize(total_voxels);
    for (float& x : *v) x = next();
  }
  for (std::size_t p = 0; p < places; ++p) {
    const std::size_t k0 = keypoints * p / places, k1 = keypoints * (p + 1) / places;
    db.place_id.push_back(static_cast<uint32_t>(p));
    db.place_center_t_ns.push_back(static_cast<int64_t>(p) * 1'666'000'000);
    for (int i = 0; i < 12; ++i) db.place_pose.push_back(i % 5 == 0 ? 1.0 : 0.0);
    db.place_keypoints.insert(db.place_keypoints.end(), {k0, k1 - k0});
    db.place_voxels.insert(db.place_voxels.end(), {p * voxels_per_place, voxels_per_place});
    for (std::size_t k = k0; k < k1; ++k) {
      db.keypoint_place.push_back(static_cast<uint32_t>(p));
      db.keypoint_voxel.push_back(static_cast<uint32_t>(k % voxels_per_place));
      db.keypoint_x.push_back(next());
      db.keypoint_y.push_back(next());
      db.keypoint_z.push_back(next());
    }
  }
  for (const auto& [name, dims] : {std::pair{"ishot", 1344}, std::pair{"shot", 352}}) {
    auto& d = db.descriptors.emplace_back();
    d.name = name;
    d.dims = dims;
    d.values.resize(keypoints * static_cast<std::size_t>(dims));
    for (float& x : d.values) x = next();
    d.status.assign(keypoints, 0);
  }

  const fs::path path = ishot::test::temp_dir() / "paper.ishotdb";
  const double write_s = seconds([&] { ishot::localizer::write_place_db(db, path); });
  const double size_gb = static_cast<double>(fs::file_size(path)) / 1e9;
  db = PlaceDb{};  // free the model before reading

  auto report = [&](const char* what, const std::function<void()>& fn) {
    evict(path);
    const double cold = seconds(fn);
    const double warm = seconds(fn);
    std::printf("%-40s cold %7.3f s (%5.2f GB/s)   warm %7.3f s (%5.2f GB/s)\n", what, cold,
                size_gb / cold, warm, size_gb / warm);
  };
  std::printf("file %.3f GB: %zu places, %zu keypoints, %zu voxels; write %.3f s\n", size_gb,
              places, keypoints, total_voxels, write_s);
  std::size_t rows = 0;
  report("read_place_db (copy, CRC)",
         [&] { rows = ishot::localizer::read_place_db(path).keypoint_place.size(); });
  EXPECT_EQ(rows, keypoints);
  report("MappedPlaceDb open (CRC over all)", [&] { MappedPlaceDb m(path); });
  report("MappedPlaceDb open (no CRC)",
         [&] { MappedPlaceDb m(path, {.verify_checksums = false}); });
  double sum = 0.0;
  report("no-CRC open + one pass over ISHOT rows", [&] {
    MappedPlaceDb m(path, {.verify_checksums = false});
    for (const float x : m.view().find_descriptors("ishot")->values) sum += x;
  });
  EXPECT_GT(sum, 0.0);
  fs::remove(path);
}

}  // namespace
