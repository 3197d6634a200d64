// libFuzzer target for the place database readers (localizer/place_db). Arbitrary bytes as a
// database file: both readers must either accept it or throw PlaceDbError (that is the contract
// for bad files), agree with each other (same section named, same content), and a view they
// accept must be indexable everywhere its own counts and spans allow: every element is touched
// so that ASan sees any access out of the file.
//
// Input: byte 0 selects the mode.
//   bit 0: readers skip the checksums (the structural checks alone must keep bounds safe);
//   bit 1: template mode: the rest is a list of 5-byte patches (u32 offset, modulo the size; u8
//          xor) applied to a small valid database built once, so the fuzzer spends its time past
//          the magic and the table instead of rediscovering them; otherwise the rest is the file;
//   bit 2: template mode: the first 4 bytes of the rest are a truncation length (mod size + 1);
//   bit 3: recompute every checksum after patching (best effort), so that verifying readers
//          reach the structural checks too.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "localizer/place_db/place_db.hpp"

namespace {

using ishot::localizer::MappedPlaceDb;
using ishot::localizer::PlaceDb;
using ishot::localizer::PlaceDbError;
using ishot::localizer::PlaceDbReadOptions;
using ishot::localizer::PlaceDbView;

const std::string& scratch_path() {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir != nullptr && *dir != '\0' ? dir : "/tmp") + "/fuzz_place_db_" +
           std::to_string(::getpid()) + ".ishotdb";
  }();
  static const bool cleanup_registered = [] {
    std::atexit([] { std::remove(path.c_str()); });  // leave no scratch file behind
    return true;
  }();
  (void)cleanup_registered;
  return path;
}

std::vector<char> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A small valid database: 3 places (one empty), 2 descriptor sections, metadata.
const std::vector<char>& template_bytes() {
  static const std::vector<char> bytes = [] {
    PlaceDb db;
    db.metadata = {{"leaf_size_m", "0.4"}, {"source.recording", "fuzz"}};
    db.add_descriptor_section("ishot", 6);
    db.add_descriptor_section("shot", 3);
    for (uint32_t p = 0; p < 3; ++p) {
      ishot::localizer::Cloud cloud;
      ishot::localizer::Normals normals;
      const uint32_t voxels = p == 1 ? 0 : 4 + p;
      normals.resize(voxels);
      for (uint32_t v = 0; v < voxels; ++v) {
        cloud.push_back(static_cast<float>(v), 1.0f, 2.0f, 3.0f);
        normals.nz[v] = 1.0f;
      }
      ishot::localizer::Keypoints keypoints;
      for (uint32_t k = 0; k < voxels / 2; ++k) keypoints.push_back(2 * k);
      ishot::localizer::DescriptorBlock a(keypoints.size(), 6), b(keypoints.size(), 3);
      if (!keypoints.empty()) b.status(0) = ishot::localizer::FeatureStatus::kDegenerateFrame;
      const ishot::localizer::DescriptorBlock* blocks[] = {&a, &b};
      db.add_place(p, 1000 * p, Eigen::Isometry3d::Identity(), cloud, normals, keypoints, blocks);
    }
    ishot::localizer::write_place_db(db, scratch_path());
    return read_file(scratch_path());
  }();
  return bytes;
}

template <class T>
T get(const std::vector<char>& b, std::size_t at) {
  T v{};
  if (at + sizeof(T) <= b.size()) std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}
template <class T>
void put(std::vector<char>& b, std::size_t at, T v) {
  if (at + sizeof(T) <= b.size()) std::memcpy(b.data() + at, &v, sizeof(T));
}
uint32_t crc_at(const std::vector<char>& b, uint64_t at, uint64_t size) {
  if (at > b.size() || size > b.size() - at) return 0;
  return ishot::localizer::crc32c({reinterpret_cast<const std::byte*>(b.data()) + at, size});
}

// docs/place-db.md: section CRCs, then the table's (header +40), then the header's (+60).
void refresh_checksums(std::vector<char>& b) {
  if (b.size() < 64) return;
  const auto n = get<uint32_t>(b, 16);
  const uint64_t table_bytes = uint64_t{n} * 64;
  if (table_bytes > b.size() - 64) return;
  for (uint32_t i = 0; i < n; ++i) {
    const std::size_t e = 64 + std::size_t{i} * 64;
    put(b, e + 48, crc_at(b, get<uint64_t>(b, e + 24), get<uint64_t>(b, e + 32)));
  }
  put(b, 40, crc_at(b, 64, table_bytes));
  put(b, 60, crc_at(b, 0, 60));
}

bool write_scratch(const std::vector<char>& b) {
  std::FILE* file = std::fopen(scratch_path().c_str(), "wb");
  if (file == nullptr) return false;
  const bool ok = b.empty() || std::fwrite(b.data(), 1, b.size(), file) == b.size();
  return (std::fclose(file) == 0) && ok;
}

// Reads every element the view's own counts and spans allow.
uint64_t touch(const PlaceDbView& v) {
  uint64_t sum = 0;
  auto add = [&](float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    sum += bits;
  };
  for (const auto& [key, value] : v.metadata) sum += key.size() + value.size();
  for (std::size_t p = 0; p < v.place_count(); ++p) {
    sum += v.place_id[p] + static_cast<uint64_t>(v.place_center_t_ns[p]);
    sum += static_cast<uint64_t>(v.T_world_base(p).translation().norm() > 0.0);
    const uint64_t k0 = v.keypoint_first(p), v0 = v.voxel_first(p);
    for (uint64_t k = k0; k < k0 + v.keypoint_count(p); ++k) {
      sum += v.keypoint_place[k];
      add(v.keypoint_x[k]);
      add(v.keypoint_y[k]);
      add(v.keypoint_z[k]);
      const uint64_t voxel = v0 + v.keypoint_voxel[k];  // within its place by the contract
      add(v.voxel_x[voxel]);
      for (const auto& d : v.descriptors) {
        sum += static_cast<uint64_t>(d.row_status(k));
        for (const float f : d.row(k)) add(f);
      }
    }
    for (uint64_t i = v0; i < v0 + v.voxel_count(p); ++i) {
      add(v.voxel_y[i]);
      add(v.voxel_z[i]);
      add(v.voxel_intensity[i]);
      add(v.voxel_nx[i]);
      add(v.voxel_ny[i]);
      add(v.voxel_nz[i]);
    }
  }
  return sum;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const uint8_t mode = data[0];
  std::vector<char> file;
  if ((mode & 2) != 0) {
    file = template_bytes();
    std::size_t at = 1;
    if ((mode & 4) != 0 && size >= 5) {
      uint32_t length;
      std::memcpy(&length, data + 1, 4);
      file.resize(length % (file.size() + 1));
      at = 5;
    }
    for (; at + 5 <= size && !file.empty(); at += 5) {
      uint32_t offset;
      std::memcpy(&offset, data + at, 4);
      file[offset % file.size()] ^= static_cast<char>(data[at + 4]);
    }
    if ((mode & 8) != 0) refresh_checksums(file);
  } else {
    file.assign(reinterpret_cast<const char*>(data) + 1,
                reinterpret_cast<const char*>(data) + size);
  }
  if (!write_scratch(file)) return 0;

  const PlaceDbReadOptions options{.verify_checksums = (mode & 1) == 0};
  std::string copy_error = "-", map_error = "-";  // "" = accepted, else the section named
  PlaceDb copy;
  try {
    copy = ishot::localizer::read_place_db(scratch_path(), options);
    copy_error.clear();
  } catch (const PlaceDbError& e) {
    copy_error = e.section();
  }
  try {
    const MappedPlaceDb mapped(scratch_path(), options);
    map_error.clear();
    const uint64_t a = touch(mapped.view());
    if (copy_error.empty() && a != touch(copy.view())) std::abort();  // readers disagree
  } catch (const PlaceDbError& e) {
    map_error = e.section();
  }
  if (copy_error != map_error) {  // both accept, or both name the same section
    std::fprintf(stderr, "readers disagree: copying '%s', mapped '%s'\n", copy_error.c_str(),
                 map_error.c_str());
    std::abort();
  }
  return 0;
}
