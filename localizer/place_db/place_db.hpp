#pragma once
// The place database: every map place (paper Sec. III-B) with its keypoints, their descriptor
// rows and the voxel cloud with normals that ICP aligns against, in one file (docs/place-db.md):
// a versioned header, a section table and one section per array, each 64-byte aligned with its
// own CRC-32C, so a reader can mmap the file and use the arrays in place. Little-endian only.
//
// Frames and units: positions in the world frame, metres; times in ns; T_world_base = the pose
// of the place centre (target <- source). Keypoints and voxels are stored place after place:
// place i owns keypoints [keypoint_first(i), +keypoint_count(i)) and voxels likewise; a
// keypoint's `voxel` indexes its own place's voxels. Descriptor section d has one row per
// keypoint (all places), float32 row-major, and a FeatureStatus byte per row.
//
// Errors: every problem with a file (I/O, truncation, checksum, version, inconsistent counts or
// spans) throws PlaceDbError naming the file and the section. A view that passed the reader's
// validation can be indexed anywhere its own counts and spans allow without going out of bounds.
// Thread-safety: all const access is safe from many threads; nothing here starts threads.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"
#include "localizer/features/descriptor.hpp"

namespace ishot::localizer {

inline constexpr uint32_t kPlaceDbFormatVersion = 1;
inline constexpr std::size_t kPlaceDbMaxDescriptorName = 11;  // "desc:" + name fits name[16]

struct PlaceDbError : std::runtime_error {
  PlaceDbError(const std::string& message, std::string section)
      : std::runtime_error(message), section_(std::move(section)) {}
  // "file", "header", "section table" or the damaged section's name (e.g. "vx.nx", "desc:shot").
  [[nodiscard]] const std::string& section() const noexcept { return section_; }

 private:
  std::string section_;
};

// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as iSCSI/ext4 use it; SSE4.2 when the
// CPU has it. crc32c("123456789") == 0xE3069283. Continue a running CRC by passing it as `crc`.
[[nodiscard]] uint32_t crc32c(std::span<const std::byte> bytes, uint32_t crc = 0) noexcept;

using PlaceDbMetadata = std::vector<std::pair<std::string, std::string>>;  // key=value, in order

// One descriptor section as stored: name ("ishot", "shot", ...), dims, rows = keypoints.
struct DescriptorSectionView {
  std::string_view name;
  int dims = 0;
  std::span<const float> values;    // rows x dims, row-major
  std::span<const uint8_t> status;  // FeatureStatus per row; values of non-ok rows are zero

  [[nodiscard]] std::size_t rows() const noexcept { return status.size(); }
  [[nodiscard]] std::span<const float> row(std::size_t i) const noexcept {
    return values.subspan(i * static_cast<std::size_t>(dims), static_cast<std::size_t>(dims));
  }
  [[nodiscard]] FeatureStatus row_status(std::size_t i) const noexcept {
    return static_cast<FeatureStatus>(status[i]);
  }
  [[nodiscard]] std::size_t count_ok() const noexcept;
};

// Non-owning: spans into a PlaceDb or a MappedPlaceDb, valid while that object lives.
struct PlaceDbView {
  std::span<const std::pair<std::string, std::string>> metadata;
  std::span<const uint32_t> place_id;          // strictly increasing
  std::span<const int64_t> place_center_t_ns;  // ns
  std::span<const double> place_pose;          // 12 per place: T_world_base [R | t], row-major
  std::span<const uint64_t> place_keypoints;   // 2 per place: first, count
  std::span<const uint64_t> place_voxels;      // 2 per place: first, count
  std::span<const uint32_t> keypoint_place;    // place id of each keypoint
  std::span<const float> keypoint_x, keypoint_y, keypoint_z;  // m, world
  std::span<const uint32_t> keypoint_voxel;                   // index into its place's voxels
  std::span<const float> voxel_x, voxel_y, voxel_z, voxel_intensity;  // m, world; raw intensity
  std::span<const float> voxel_nx, voxel_ny, voxel_nz;                // unit normal, 0 if none
  std::vector<DescriptorSectionView> descriptors;                     // in file order

  [[nodiscard]] std::size_t place_count() const noexcept { return place_id.size(); }
  [[nodiscard]] std::size_t keypoint_count() const noexcept { return keypoint_place.size(); }
  [[nodiscard]] std::size_t voxel_count() const noexcept { return voxel_x.size(); }
  [[nodiscard]] uint64_t keypoint_first(std::size_t p) const { return place_keypoints[2 * p]; }
  [[nodiscard]] uint64_t keypoint_count(std::size_t p) const { return place_keypoints[2 * p + 1]; }
  [[nodiscard]] uint64_t voxel_first(std::size_t p) const { return place_voxels[2 * p]; }
  [[nodiscard]] uint64_t voxel_count(std::size_t p) const { return place_voxels[2 * p + 1]; }
  [[nodiscard]] Eigen::Isometry3d T_world_base(std::size_t p) const;
  // nullptr when the database has no section of that name.
  [[nodiscard]] const DescriptorSectionView* find_descriptors(std::string_view name) const;
};

// The owning, in-memory model: the file's arrays as vectors (same names and layout as the view).
// Build it with add_place(), or fill the vectors directly; write_place_db() validates either way.
struct PlaceDbDescriptors {
  std::string name;  // [a-z0-9_-], 1..kPlaceDbMaxDescriptorName characters
  int dims = 0;
  std::vector<float> values;
  std::vector<uint8_t> status;
};

struct PlaceDb {
  PlaceDbMetadata metadata;  // keys without '=' or newline, values without newline
  std::vector<uint32_t> place_id;
  std::vector<int64_t> place_center_t_ns;
  std::vector<double> place_pose;
  std::vector<uint64_t> place_keypoints, place_voxels;
  std::vector<uint32_t> keypoint_place;
  std::vector<float> keypoint_x, keypoint_y, keypoint_z;
  std::vector<uint32_t> keypoint_voxel;
  std::vector<float> voxel_x, voxel_y, voxel_z, voxel_intensity, voxel_nx, voxel_ny, voxel_nz;
  std::vector<PlaceDbDescriptors> descriptors;

  // Declares a descriptor section (before the first add_place). Throws PlaceDbError on a bad or
  // duplicate name or dims <= 0.
  void add_descriptor_section(std::string name, int dims);
  // Appends one place: its voxels (world frame) with normals, its keypoints (indices into
  // `voxels`; positions are copied from there) and one block per declared descriptor section, in
  // declaration order, with rows == keypoints.size(). Throws PlaceDbError on any mismatch.
  void add_place(uint32_t id, int64_t center_t_ns, const Eigen::Isometry3d& T_world_base,
                 const Cloud& voxels, const Normals& normals, const Keypoints& keypoints,
                 std::span<const DescriptorBlock* const> blocks);
  [[nodiscard]] PlaceDbView view() const;
};

struct PlaceDbWriteOptions {
  bool fsync = false;  // fsync the file and its folder before returning (durable on power loss)
};
// Validates (as the reader does), writes PATH.tmp-<pid> and renames it to `path`: readers see
// the old file or the new one, never half of one. Throws PlaceDbError.
void write_place_db(const PlaceDbView& db, const std::filesystem::path& path,
                    const PlaceDbWriteOptions& options = {});
void write_place_db(const PlaceDb& db, const std::filesystem::path& path,
                    const PlaceDbWriteOptions& options = {});

struct PlaceDbReadOptions {
  // Off skips every CRC (header, table, sections) but keeps all structural checks: for trusted
  // files when open time matters. Bounds stay safe either way.
  bool verify_checksums = true;
};

// Copying read: every section read into vectors. Throws PlaceDbError.
[[nodiscard]] PlaceDb read_place_db(const std::filesystem::path& path,
                                    const PlaceDbReadOptions& options = {});

struct PlaceDbSectionInfo {
  std::string name;
  std::string type;                          // "u8", "u32", "u64", "i64", "f32", "f64", "text"
  uint32_t width = 0;                        // values per element
  uint64_t offset = 0, size = 0, count = 0;  // bytes, bytes, elements
  uint32_t crc32c = 0;
};

// Memory-mapped, read-only view. Open validates everything (and with verify_checksums reads
// every byte once); afterwards accesses only touch the pages they need. The file must not be
// truncated by another process while mapped (SIGBUS); write_place_db never does that.
class MappedPlaceDb {
 public:
  explicit MappedPlaceDb(const std::filesystem::path& path, const PlaceDbReadOptions& options = {});
  ~MappedPlaceDb();
  MappedPlaceDb(MappedPlaceDb&&) noexcept;
  MappedPlaceDb& operator=(MappedPlaceDb&&) noexcept;

  [[nodiscard]] const PlaceDbView& view() const noexcept;
  [[nodiscard]] const std::vector<PlaceDbSectionInfo>& sections() const noexcept;
  [[nodiscard]] uint64_t file_size() const noexcept;
  [[nodiscard]] uint32_t format_version() const noexcept;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace ishot::localizer
