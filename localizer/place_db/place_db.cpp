#include "localizer/place_db/place_db.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

// The arrays are used in place from the mapping, so the host must share the file's byte order.
static_assert(std::endian::native == std::endian::little, "the place database is little-endian");

namespace ishot::localizer {
namespace {

// ---- CRC-32C ----

constexpr uint32_t kCrc32cPolyReflected = 0x82F63B78u;  // Castagnoli 0x1EDC6F41, bit-reversed

constexpr std::array<uint32_t, 256> make_crc_table() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1u) ? (c >> 1) ^ kCrc32cPolyReflected : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr std::array<uint32_t, 256> kCrcTable = make_crc_table();

uint32_t crc32c_bytewise(const unsigned char* p, std::size_t n, uint32_t c) noexcept {
  for (std::size_t i = 0; i < n; ++i) c = kCrcTable[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return c;
}

#if defined(__x86_64__)
__attribute__((target("sse4.2"))) uint32_t crc32c_sse42(const unsigned char* p, std::size_t n,
                                                        uint32_t c) noexcept {
  uint64_t c64 = c;
  for (; n >= 8; n -= 8, p += 8) {
    uint64_t v;
    std::memcpy(&v, p, 8);
    c64 = _mm_crc32_u64(c64, v);
  }
  auto c32 = static_cast<uint32_t>(c64);
  for (; n > 0; --n, ++p) c32 = _mm_crc32_u8(c32, *p);
  return c32;
}
bool has_sse42() noexcept {
  // Function-local: __builtin_cpu_init must run first when called from a static initialiser.
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("sse4.2") != 0;
  }();
  return has;
}
#endif

// ---- The byte layout (docs/place-db.md) ----

constexpr std::array<char, 8> kMagic = {'I', 'S', 'H', 'O', 'T', 'D', 'B', '\0'};
constexpr uint32_t kEndianMarker = 0x01020304u;  // reads 0x04030201 in a big-endian file
constexpr std::size_t kHeaderSize = 64;
constexpr std::size_t kEntrySize = 64;
constexpr std::size_t kNameSize = 16;
constexpr uint64_t kAlignment = 64;  // section offsets: cache lines, and any type's alignment
constexpr uint32_t kMaxSections = 4096;
constexpr uint8_t kMaxStatus = static_cast<uint8_t>(FeatureStatus::kNoNormal);

// Header field offsets.
constexpr std::size_t kHMagic = 0, kHVersion = 8, kHEndian = 12, kHSectionCount = 16,
                      kHEntrySize = 20, kHTableOffset = 24, kHFileSize = 32, kHTableCrc = 40,
                      kHReserved = 44, kHHeaderCrc = 60;
// Table entry field offsets.
constexpr std::size_t kEName = 0, kEType = 16, kEWidth = 20, kEOffset = 24, kESize = 32,
                      kECount = 40, kECrc = 48, kEReserved = 52;

enum class ElemType : uint32_t {
  kText = 1,
  kU8 = 2,
  kU32 = 3,
  kU64 = 4,
  kI64 = 5,
  kF32 = 6,
  kF64 = 7
};

std::optional<uint32_t> elem_size(uint32_t type) noexcept {
  switch (static_cast<ElemType>(type)) {
    case ElemType::kText:
    case ElemType::kU8:
      return 1;
    case ElemType::kU32:
    case ElemType::kF32:
      return 4;
    case ElemType::kU64:
    case ElemType::kI64:
    case ElemType::kF64:
      return 8;
  }
  return std::nullopt;
}

const char* type_name(uint32_t type) noexcept {
  switch (static_cast<ElemType>(type)) {
    case ElemType::kText:
      return "text";
    case ElemType::kU8:
      return "u8";
    case ElemType::kU32:
      return "u32";
    case ElemType::kU64:
      return "u64";
    case ElemType::kI64:
      return "i64";
    case ElemType::kF32:
      return "f32";
    case ElemType::kF64:
      return "f64";
  }
  return "?";
}

// The fixed sections, in file order. Counts: P places, K keypoints, V voxels.
enum class Count { kText, kPlaces, kKeypoints, kVoxels };
struct FixedSection {
  const char* name;
  ElemType type;
  uint32_t width;
  Count count;
};
constexpr std::array<FixedSection, 17> kFixed{{
    {"meta", ElemType::kText, 1, Count::kText},
    {"place.id", ElemType::kU32, 1, Count::kPlaces},
    {"place.t_ns", ElemType::kI64, 1, Count::kPlaces},
    {"place.pose", ElemType::kF64, 12, Count::kPlaces},
    {"place.kp", ElemType::kU64, 2, Count::kPlaces},
    {"place.vx", ElemType::kU64, 2, Count::kPlaces},
    {"kp.place", ElemType::kU32, 1, Count::kKeypoints},
    {"kp.x", ElemType::kF32, 1, Count::kKeypoints},
    {"kp.y", ElemType::kF32, 1, Count::kKeypoints},
    {"kp.z", ElemType::kF32, 1, Count::kKeypoints},
    {"kp.voxel", ElemType::kU32, 1, Count::kKeypoints},
    {"vx.x", ElemType::kF32, 1, Count::kVoxels},
    {"vx.y", ElemType::kF32, 1, Count::kVoxels},
    {"vx.z", ElemType::kF32, 1, Count::kVoxels},
    {"vx.intensity", ElemType::kF32, 1, Count::kVoxels},
    {"vx.nx", ElemType::kF32, 1, Count::kVoxels},
    {"vx.ny", ElemType::kF32, 1, Count::kVoxels},
}};
constexpr FixedSection kVoxelNz{"vx.nz", ElemType::kF32, 1, Count::kVoxels};
constexpr std::size_t kFixedCount = kFixed.size() + 1;  // + vx.nz
constexpr std::string_view kDescPrefix = "desc:", kStatPrefix = "stat:";

const FixedSection& fixed(std::size_t i) { return i < kFixed.size() ? kFixed[i] : kVoxelNz; }

// ---- Errors ----

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& section,
                       const std::string& what) {
  std::string where;  // a problem of the file as a whole needs no "where"
  if (section == "header" || section == "section table")
    where = section + ": ";
  else if (section != "file")
    where = "section '" + section + "': ";
  throw PlaceDbError("place database " + path.string() + ": " + where + what, section);
}

std::string hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08X", v);
  return buf;
}

// ---- Little-endian field access (host is little-endian: see the static_assert) ----

template <class T>
T load(std::span<const std::byte> bytes, std::size_t at) noexcept {
  T v;
  std::memcpy(&v, bytes.data() + at, sizeof(T));
  return v;
}
template <class T>
void store(std::span<std::byte> bytes, std::size_t at, T v) noexcept {
  std::memcpy(bytes.data() + at, &v, sizeof(T));
}

uint32_t crc_of(const void* data, std::size_t size) noexcept {
  return crc32c({static_cast<const std::byte*>(data), size});
}

uint64_t align_up(uint64_t v) noexcept { return (v + kAlignment - 1) / kAlignment * kAlignment; }

bool valid_descriptor_name(std::string_view name) noexcept {
  if (name.empty() || name.size() > kPlaceDbMaxDescriptorName) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}

// ---- Content validation: shared by the writer and both readers ----

template <class T>
void expect_size(const std::filesystem::path& path, const char* section, std::span<const T> s,
                 std::size_t expected, const char* of) {
  if (s.size() != expected)
    fail(path, section,
         "has " + std::to_string(s.size()) + " values, expected " + std::to_string(expected) +
             " (" + of + ")");
}

// Every count against every other and every span against its array, so that any index a view's
// own spans allow is in bounds.
void validate(const PlaceDbView& v, const std::filesystem::path& path) {
  const std::size_t places = v.place_id.size();
  const std::size_t keypoints = v.keypoint_place.size();
  const std::size_t voxels = v.voxel_x.size();
  expect_size(path, "place.t_ns", v.place_center_t_ns, places, "one per place");
  expect_size(path, "place.pose", v.place_pose, 12 * places, "12 per place");
  expect_size(path, "place.kp", v.place_keypoints, 2 * places, "2 per place");
  expect_size(path, "place.vx", v.place_voxels, 2 * places, "2 per place");
  expect_size(path, "kp.x", v.keypoint_x, keypoints, "one per keypoint");
  expect_size(path, "kp.y", v.keypoint_y, keypoints, "one per keypoint");
  expect_size(path, "kp.z", v.keypoint_z, keypoints, "one per keypoint");
  expect_size(path, "kp.voxel", v.keypoint_voxel, keypoints, "one per keypoint");
  expect_size(path, "vx.y", v.voxel_y, voxels, "one per voxel");
  expect_size(path, "vx.z", v.voxel_z, voxels, "one per voxel");
  expect_size(path, "vx.intensity", v.voxel_intensity, voxels, "one per voxel");
  expect_size(path, "vx.nx", v.voxel_nx, voxels, "one per voxel");
  expect_size(path, "vx.ny", v.voxel_ny, voxels, "one per voxel");
  expect_size(path, "vx.nz", v.voxel_nz, voxels, "one per voxel");

  for (const auto& [key, value] : v.metadata) {
    if (key.empty() || key.find_first_of("=\n") != std::string::npos ||
        value.find('\n') != std::string::npos)
      fail(path, "meta", "key '" + key + "' or its value contains '=' or a newline, or is empty");
  }
  for (std::size_t p = 1; p < places; ++p) {
    if (v.place_id[p] <= v.place_id[p - 1])
      fail(path, "place.id",
           "ids not strictly increasing at place " + std::to_string(p) + " (" +
               std::to_string(v.place_id[p - 1]) + " then " + std::to_string(v.place_id[p]) + ")");
  }
  for (std::size_t i = 0; i < v.place_pose.size(); ++i) {
    if (!std::isfinite(v.place_pose[i]))
      fail(path, "place.pose", "non-finite value in the pose of place " + std::to_string(i / 12));
  }
  // Spans tile the arrays place after place: first(p) = sum of the counts before p.
  auto check_tiling = [&](std::span<const uint64_t> spans, std::size_t total, const char* section,
                          const char* what) {
    uint64_t next = 0;
    for (std::size_t p = 0; p < places; ++p) {
      const uint64_t first = spans[2 * p], count = spans[2 * p + 1];
      if (first != next || count > total - next)
        fail(path, section,
             "place " + std::to_string(p) + " claims " + what + " [" + std::to_string(first) +
                 ", +" + std::to_string(count) + "), expected first " + std::to_string(next) +
                 " and at most " + std::to_string(total - next) + " (of " + std::to_string(total) +
                 ")");
      next += count;
    }
    if (next != total)
      fail(path, section,
           "the places' spans cover " + std::to_string(next) + " " + what + " of " +
               std::to_string(total));
  };
  check_tiling(v.place_keypoints, keypoints, "place.kp", "keypoints");
  check_tiling(v.place_voxels, voxels, "place.vx", "voxels");
  for (std::size_t p = 0; p < places; ++p) {
    const uint64_t first = v.keypoint_first(p), end = first + v.keypoint_count(p);
    for (uint64_t k = first; k < end; ++k) {
      if (v.keypoint_place[k] != v.place_id[p])
        fail(path, "kp.place",
             "keypoint " + std::to_string(k) + " names place " +
                 std::to_string(v.keypoint_place[k]) + " but lies in the span of place " +
                 std::to_string(v.place_id[p]));
      if (v.keypoint_voxel[k] >= v.voxel_count(p))
        fail(path, "kp.voxel",
             "keypoint " + std::to_string(k) + " indexes voxel " +
                 std::to_string(v.keypoint_voxel[k]) + " of a place with " +
                 std::to_string(v.voxel_count(p)) + " voxels");
    }
  }
  for (std::size_t d = 0; d < v.descriptors.size(); ++d) {
    const DescriptorSectionView& s = v.descriptors[d];
    const std::string desc = std::string(kDescPrefix) + std::string(s.name);
    const std::string stat = std::string(kStatPrefix) + std::string(s.name);
    if (!valid_descriptor_name(s.name))
      fail(path, desc,
           "descriptor name must be 1.." + std::to_string(kPlaceDbMaxDescriptorName) +
               " characters of [a-z0-9_-]");
    for (std::size_t e = 0; e < d; ++e) {
      if (v.descriptors[e].name == s.name) fail(path, desc, "appears twice");
    }
    if (s.dims <= 0) fail(path, desc, "dims " + std::to_string(s.dims) + " (must be > 0)");
    expect_size(path, stat.c_str(), s.status, keypoints, "one status per keypoint");
    expect_size(path, desc.c_str(), s.values, keypoints * static_cast<std::size_t>(s.dims),
                "keypoints x dims");
    for (std::size_t r = 0; r < s.status.size(); ++r) {
      if (s.status[r] > kMaxStatus)
        fail(path, stat,
             "row " + std::to_string(r) + " has unknown status " + std::to_string(s.status[r]));
    }
  }
}

// ---- Header and section table ----

struct Entry {
  std::string name;
  uint32_t type = 0, width = 0;
  uint64_t offset = 0, size = 0, count = 0;
  uint32_t crc = 0;
};

struct Header {
  uint32_t version = 0, section_count = 0, table_crc = 0;
  uint64_t file_size = 0;
  [[nodiscard]] uint64_t table_end() const noexcept {
    return kHeaderSize + uint64_t{section_count} * kEntrySize;
  }
};

Header parse_header(std::span<const std::byte> bytes, uint64_t file_size, bool verify,
                    const std::filesystem::path& path) {
  if (file_size < kHeaderSize)
    fail(path, "header",
         "truncated: the file has " + std::to_string(file_size) + " bytes, the header needs " +
             std::to_string(kHeaderSize));
  if (std::memcmp(bytes.data() + kHMagic, kMagic.data(), kMagic.size()) != 0)
    fail(path, "header", "bad magic (not an ishot place database: expected \"ISHOTDB\\0\")");
  if (verify) {
    const uint32_t stored = load<uint32_t>(bytes, kHHeaderCrc);
    const uint32_t actual = crc32c(bytes.first(kHHeaderCrc));
    if (stored != actual)
      fail(path, "header",
           "checksum mismatch: stored CRC-32C " + hex32(stored) + ", computed " + hex32(actual));
  }
  const uint32_t marker = load<uint32_t>(bytes, kHEndian);
  if (marker != kEndianMarker)
    fail(path, "header",
         "endianness marker " + hex32(marker) + " (expected " + hex32(kEndianMarker) +
             "): written on a host of the other byte order, which this reader does not convert");
  Header h;
  h.version = load<uint32_t>(bytes, kHVersion);
  if (h.version != kPlaceDbFormatVersion)
    fail(path, "header",
         "unknown format version " + std::to_string(h.version) + " (this build reads version " +
             std::to_string(kPlaceDbFormatVersion) + ")");
  h.section_count = load<uint32_t>(bytes, kHSectionCount);
  h.file_size = load<uint64_t>(bytes, kHFileSize);
  h.table_crc = load<uint32_t>(bytes, kHTableCrc);
  if (load<uint32_t>(bytes, kHEntrySize) != kEntrySize ||
      load<uint64_t>(bytes, kHTableOffset) != kHeaderSize)
    fail(path, "header", "section table entry size or offset is not 64 (format version 1)");
  if (h.section_count > kMaxSections)
    fail(
        path, "header",
        std::to_string(h.section_count) + " sections (limit " + std::to_string(kMaxSections) + ")");
  for (std::size_t i = kHReserved; i < kHHeaderCrc; ++i) {
    if (bytes[i] != std::byte{0}) fail(path, "header", "reserved bytes are not zero");
  }
  return h;
}

std::vector<Entry> parse_table(std::span<const std::byte> table, const Header& h,
                               uint64_t file_size, bool verify, const std::filesystem::path& path) {
  if (verify) {
    const uint32_t actual = crc32c(table);
    if (actual != h.table_crc)
      fail(path, "section table",
           "checksum mismatch: stored CRC-32C " + hex32(h.table_crc) + ", computed " +
               hex32(actual));
  }
  std::vector<Entry> entries(h.section_count);
  uint64_t previous_end = h.table_end();
  for (uint32_t i = 0; i < h.section_count; ++i) {
    const std::span<const std::byte> e = table.subspan(std::size_t{i} * kEntrySize, kEntrySize);
    Entry& s = entries[i];
    const auto* name = reinterpret_cast<const char*>(e.data() + kEName);
    s.name.assign(name, strnlen(name, kNameSize));
    const std::string label = "entry " + std::to_string(i);
    for (std::size_t c = s.name.size(); c < kNameSize; ++c) {
      if (name[c] != '\0') fail(path, "section table", label + ": name is not NUL-padded");
    }
    if (s.name.empty() ||
        !std::all_of(s.name.begin(), s.name.end(), [](char c) { return c > ' ' && c < 0x7F; }))
      fail(path, "section table", label + ": name empty or not printable ASCII");
    for (uint32_t j = 0; j < i; ++j) {
      if (entries[j].name == s.name) fail(path, "section table", "section '" + s.name + "' twice");
    }
    s.type = load<uint32_t>(e, kEType);
    s.width = load<uint32_t>(e, kEWidth);
    s.offset = load<uint64_t>(e, kEOffset);
    s.size = load<uint64_t>(e, kESize);
    s.count = load<uint64_t>(e, kECount);
    s.crc = load<uint32_t>(e, kECrc);
    for (std::size_t c = kEReserved; c < kEntrySize; ++c) {
      if (e[c] != std::byte{0}) fail(path, s.name, "reserved bytes of its table entry not zero");
    }
    const std::optional<uint32_t> esize = elem_size(s.type);
    if (!esize) fail(path, s.name, "unknown element type " + std::to_string(s.type));
    if (s.width == 0) fail(path, s.name, "element width 0");
    // size == count * width * esize, without overflow.
    const uint64_t per_element = uint64_t{s.width} * *esize;
    if (s.count > std::numeric_limits<uint64_t>::max() / per_element ||
        s.count * per_element != s.size)
      fail(path, s.name,
           "size " + std::to_string(s.size) + " bytes does not hold " + std::to_string(s.count) +
               " elements of " + std::to_string(s.width) + " x " + type_name(s.type));
    // Canonical layout: each section starts at the first 64-byte boundary after the previous
    // one (or the table), so sections never overlap and padding is < 64 bytes.
    if (s.offset != align_up(previous_end))
      fail(path, s.name,
           "offset " + std::to_string(s.offset) + ", expected " +
               std::to_string(align_up(previous_end)) +
               " (the first 64-byte boundary after the preceding data)");
    if (s.offset > file_size || s.size > file_size - s.offset)
      fail(path, s.name,
           "truncated: the section needs bytes [" + std::to_string(s.offset) + ", +" +
               std::to_string(s.size) + "), the file has " + std::to_string(file_size));
    previous_end = s.offset + s.size;
  }
  if (previous_end != file_size)
    fail(path, "file", std::to_string(file_size - previous_end) + " bytes after the last section");
  if (h.file_size != file_size)
    fail(path, "header",
         "file size field says " + std::to_string(h.file_size) + " bytes, the file has " +
             std::to_string(file_size));
  return entries;
}

// Where each fixed section and each descriptor pair sits in the table; checks types, widths and
// element counts against P, K and V.
struct Layout {
  std::array<std::size_t, kFixedCount> fixed{};
  struct Descriptor {
    std::size_t desc = 0, stat = 0;
    std::string name;
  };
  std::vector<Descriptor> descriptors;
  uint64_t places = 0, keypoints = 0, voxels = 0;
};

Layout locate(const std::vector<Entry>& entries, const std::filesystem::path& path) {
  Layout layout;
  auto find = [&](std::string_view name) -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < entries.size(); ++i) {
      if (entries[i].name == name) return i;
    }
    return std::nullopt;
  };
  auto count_of = [&](Count c) {
    return c == Count::kPlaces ? layout.places
                               : (c == Count::kKeypoints ? layout.keypoints : layout.voxels);
  };
  const auto place_id = find("place.id"), kp_place = find("kp.place"), vx_x = find("vx.x");
  if (place_id) layout.places = entries[*place_id].count;
  if (kp_place) layout.keypoints = entries[*kp_place].count;
  if (vx_x) layout.voxels = entries[*vx_x].count;
  for (std::size_t f = 0; f < kFixedCount; ++f) {
    const FixedSection& want = fixed(f);
    const auto at = find(want.name);
    if (!at) fail(path, want.name, "missing");
    const Entry& e = entries[*at];
    if (e.type != static_cast<uint32_t>(want.type) || e.width != want.width)
      fail(path, want.name,
           std::string("is ") + std::to_string(e.width) + " x " + type_name(e.type) +
               ", expected " + std::to_string(want.width) + " x " +
               type_name(static_cast<uint32_t>(want.type)));
    if (want.count != Count::kText && e.count != count_of(want.count))
      fail(path, want.name,
           "holds " + std::to_string(e.count) + " elements, expected " +
               std::to_string(count_of(want.count)) +
               (want.count == Count::kPlaces
                    ? " (places, from place.id)"
                    : (want.count == Count::kKeypoints ? " (keypoints, from kp.place)"
                                                       : " (voxels, from vx.x)")));
    layout.fixed[f] = *at;
  }
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const Entry& e = entries[i];
    const std::string_view name = e.name;
    const bool is_desc = name.starts_with(kDescPrefix), is_stat = name.starts_with(kStatPrefix);
    if (!is_desc && !is_stat) continue;  // a fixed or an unknown (ignored, still checksummed) one
    const std::string base(name.substr(kDescPrefix.size()));
    const std::string partner = std::string(is_desc ? kStatPrefix : kDescPrefix) + base;
    const auto other = find(partner);
    if (!other) fail(path, e.name, "has no matching section '" + partner + "'");
    if (!valid_descriptor_name(base))
      fail(path, e.name, "descriptor name must be 1..11 characters of [a-z0-9_-]");
    if (is_desc) {
      if (e.type != static_cast<uint32_t>(ElemType::kF32))
        fail(path, e.name, std::string("is ") + type_name(e.type) + ", expected f32");
      const Entry& s = entries[*other];
      if (s.type != static_cast<uint32_t>(ElemType::kU8) || s.width != 1)
        fail(path, s.name, "is not 1 x u8");
      if (e.count != layout.keypoints)
        fail(path, e.name,
             "has " + std::to_string(e.count) + " rows, expected " +
                 std::to_string(layout.keypoints) + " (keypoints)");
      if (s.count != layout.keypoints)
        fail(path, s.name,
             "has " + std::to_string(s.count) + " rows, expected " +
                 std::to_string(layout.keypoints) + " (keypoints)");
      if (e.width > static_cast<uint32_t>(std::numeric_limits<int>::max()))
        fail(path, e.name, "dims too large");
      layout.descriptors.push_back({i, *other, base});
    }
  }
  return layout;
}

PlaceDbMetadata parse_metadata(std::string_view text, const std::filesystem::path& path) {
  PlaceDbMetadata metadata;
  std::size_t line = 1;
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    if (end == std::string_view::npos) fail(path, "meta", "last line has no newline");
    const std::string_view l = text.substr(0, end);
    const std::size_t eq = l.find('=');
    if (eq == std::string_view::npos || eq == 0)
      fail(path, "meta", "line " + std::to_string(line) + " is not key=value");
    metadata.emplace_back(std::string(l.substr(0, eq)), std::string(l.substr(eq + 1)));
    text.remove_prefix(end + 1);
    ++line;
  }
  return metadata;
}

std::string format_metadata(std::span<const std::pair<std::string, std::string>> metadata) {
  std::string text;
  for (const auto& [key, value] : metadata) text += key + "=" + value + "\n";
  return text;
}

void check_section_crc(const Entry& e, std::span<const std::byte> data,
                       const std::filesystem::path& path) {
  const uint32_t actual = crc32c(data);
  if (actual != e.crc)
    fail(path, e.name,
         "checksum mismatch: stored CRC-32C " + hex32(e.crc) + ", computed " + hex32(actual) +
             " over " + std::to_string(e.size) + " bytes at offset " + std::to_string(e.offset));
}

void check_padding_zero(std::span<const std::byte> padding, const Entry& next,
                        const std::filesystem::path& path) {
  for (const std::byte b : padding) {
    if (b != std::byte{0}) fail(path, next.name, "the padding before the section is not zero");
  }
}

// ---- POSIX file helpers ----

std::string errno_text() { return std::strerror(errno); }

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(Fd&& other) noexcept : fd_(other.release()) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  [[nodiscard]] int get() const noexcept { return fd_; }
  int release() noexcept { return std::exchange(fd_, -1); }

 private:
  int fd_;
};

Fd open_for_reading(const std::filesystem::path& path, uint64_t* size) {
  Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) fail(path, "file", "cannot open: " + errno_text());
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) fail(path, "file", "cannot stat: " + errno_text());
  if (!S_ISREG(st.st_mode)) fail(path, "file", "not a regular file");
  *size = static_cast<uint64_t>(st.st_size);
  return fd;
}

// Reads exactly `size` bytes at `offset`; a short read means the file shrank under us.
void pread_exact(int fd, void* dst, uint64_t size, uint64_t offset, const std::string& section,
                 const std::filesystem::path& path) {
  auto* out = static_cast<char*>(dst);
  while (size > 0) {
    const ssize_t n = ::pread(fd, out, static_cast<std::size_t>(std::min<uint64_t>(size, 1u << 30)),
                              static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(path, section, "read error: " + errno_text());
    if (n == 0) fail(path, section, "truncated while reading");
    out += n;
    size -= static_cast<uint64_t>(n);
    offset += static_cast<uint64_t>(n);
  }
}

void write_all(int fd, const void* src, std::size_t size, const std::filesystem::path& path) {
  const auto* in = static_cast<const char*>(src);
  while (size > 0) {
    const ssize_t n = ::write(fd, in, std::min<std::size_t>(size, 1u << 30));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(path, "file", "write error: " + errno_text());
    in += n;
    size -= static_cast<std::size_t>(n);
  }
}

// A section about to be written: its table entry and the bytes.
struct OutSection {
  std::string name;
  ElemType type;
  uint32_t width;
  uint64_t count;
  const void* data;
  uint64_t size;
};

template <class T>
OutSection out_section(std::string name, ElemType type, uint32_t width, std::span<const T> s) {
  return {std::move(name), type, width, s.size() / width, s.data(), s.size_bytes()};
}

}  // namespace

// ---- Public: CRC, views, model ----

uint32_t crc32c(std::span<const std::byte> bytes, uint32_t crc) noexcept {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
#if defined(__x86_64__)
  if (has_sse42()) return ~crc32c_sse42(p, bytes.size(), ~crc);
#endif
  return ~crc32c_bytewise(p, bytes.size(), ~crc);
}

std::size_t DescriptorSectionView::count_ok() const noexcept {
  return static_cast<std::size_t>(
      std::count(status.begin(), status.end(), static_cast<uint8_t>(FeatureStatus::kOk)));
}

Eigen::Isometry3d PlaceDbView::T_world_base(std::size_t p) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const double* m = place_pose.data() + 12 * p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m[4 * r + c];
  }
  return T;
}

const DescriptorSectionView* PlaceDbView::find_descriptors(std::string_view name) const {
  for (const DescriptorSectionView& d : descriptors) {
    if (d.name == name) return &d;
  }
  return nullptr;
}

void PlaceDb::add_descriptor_section(std::string name, int dims) {
  const std::string section = std::string(kDescPrefix) + name;
  if (!valid_descriptor_name(name))
    throw PlaceDbError(
        "place database: descriptor name '" + name + "' must be 1..11 characters of [a-z0-9_-]",
        section);
  if (dims <= 0)
    throw PlaceDbError("place database: descriptor '" + name + "' needs dims > 0", section);
  for (const PlaceDbDescriptors& d : descriptors) {
    if (d.name == name)
      throw PlaceDbError("place database: descriptor '" + name + "' declared twice", section);
  }
  if (!keypoint_place.empty())
    throw PlaceDbError("place database: declare descriptor '" + name + "' before adding places",
                       section);
  descriptors.push_back({std::move(name), dims, {}, {}});
}

void PlaceDb::add_place(uint32_t id, int64_t center_t_ns, const Eigen::Isometry3d& T_world_base,
                        const Cloud& voxels, const Normals& normals, const Keypoints& keypoints,
                        std::span<const DescriptorBlock* const> blocks) {
  auto refuse = [&](const std::string& section, const std::string& what) {
    throw PlaceDbError("place database: add_place(" + std::to_string(id) + "): " + what, section);
  };
  if (!place_id.empty() && id <= place_id.back())
    refuse("place.id", "id not above the previous place's " + std::to_string(place_id.back()));
  if (voxels.y.size() != voxels.size() || voxels.z.size() != voxels.size() ||
      voxels.intensity.size() != voxels.size() || normals.size() != voxels.size() ||
      normals.ny.size() != voxels.size() || normals.nz.size() != voxels.size())
    refuse("vx.x", "voxel and normal arrays differ in length");
  if (voxels.size() > std::numeric_limits<uint32_t>::max())
    refuse("vx.x", "more than 2^32 - 1 voxels in one place");
  for (const uint32_t k : keypoints) {
    if (k >= voxels.size())
      refuse("kp.voxel", "keypoint index " + std::to_string(k) + " beyond " +
                             std::to_string(voxels.size()) + " voxels");
  }
  if (blocks.size() != descriptors.size())
    refuse("desc", std::to_string(blocks.size()) + " descriptor blocks for " +
                       std::to_string(descriptors.size()) + " declared sections");
  for (std::size_t d = 0; d < blocks.size(); ++d) {
    const DescriptorBlock* b = blocks[d];
    if (b == nullptr || b->rows() != keypoints.size() || b->dims() != descriptors[d].dims)
      refuse(std::string(kDescPrefix) + descriptors[d].name,
             "block is missing or not keypoints x " + std::to_string(descriptors[d].dims));
  }

  place_id.push_back(id);
  place_center_t_ns.push_back(center_t_ns);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) place_pose.push_back(T_world_base.matrix()(r, c));
  }
  place_keypoints.push_back(keypoint_place.size());
  place_keypoints.push_back(keypoints.size());
  place_voxels.push_back(voxel_x.size());
  place_voxels.push_back(voxels.size());
  for (const uint32_t k : keypoints) {
    keypoint_place.push_back(id);
    keypoint_x.push_back(voxels.x[k]);
    keypoint_y.push_back(voxels.y[k]);
    keypoint_z.push_back(voxels.z[k]);
    keypoint_voxel.push_back(k);
  }
  auto append = [](std::vector<float>& to, const std::vector<float>& from) {
    to.insert(to.end(), from.begin(), from.end());
  };
  append(voxel_x, voxels.x);
  append(voxel_y, voxels.y);
  append(voxel_z, voxels.z);
  append(voxel_intensity, voxels.intensity);
  append(voxel_nx, normals.nx);
  append(voxel_ny, normals.ny);
  append(voxel_nz, normals.nz);
  for (std::size_t d = 0; d < blocks.size(); ++d) {
    const DescriptorBlock& b = *blocks[d];
    PlaceDbDescriptors& s = descriptors[d];
    s.values.insert(s.values.end(), b.data(),
                    b.data() + b.rows() * static_cast<std::size_t>(b.dims()));
    for (std::size_t r = 0; r < b.rows(); ++r)
      s.status.push_back(static_cast<uint8_t>(b.status(r)));
  }
}

PlaceDbView PlaceDb::view() const {
  PlaceDbView v;
  v.metadata = metadata;
  v.place_id = place_id;
  v.place_center_t_ns = place_center_t_ns;
  v.place_pose = place_pose;
  v.place_keypoints = place_keypoints;
  v.place_voxels = place_voxels;
  v.keypoint_place = keypoint_place;
  v.keypoint_x = keypoint_x;
  v.keypoint_y = keypoint_y;
  v.keypoint_z = keypoint_z;
  v.keypoint_voxel = keypoint_voxel;
  v.voxel_x = voxel_x;
  v.voxel_y = voxel_y;
  v.voxel_z = voxel_z;
  v.voxel_intensity = voxel_intensity;
  v.voxel_nx = voxel_nx;
  v.voxel_ny = voxel_ny;
  v.voxel_nz = voxel_nz;
  for (const PlaceDbDescriptors& d : descriptors)
    v.descriptors.push_back({d.name, d.dims, d.values, d.status});
  return v;
}

// ---- Writer ----

void write_place_db(const PlaceDbView& db, const std::filesystem::path& path,
                    const PlaceDbWriteOptions& options) {
  validate(db, path);
  const std::string meta = format_metadata(db.metadata);

  std::vector<OutSection> sections;
  sections.push_back({"meta", ElemType::kText, 1, meta.size(), meta.data(), meta.size()});
  sections.push_back(out_section("place.id", ElemType::kU32, 1, db.place_id));
  sections.push_back(out_section("place.t_ns", ElemType::kI64, 1, db.place_center_t_ns));
  sections.push_back(out_section("place.pose", ElemType::kF64, 12, db.place_pose));
  sections.push_back(out_section("place.kp", ElemType::kU64, 2, db.place_keypoints));
  sections.push_back(out_section("place.vx", ElemType::kU64, 2, db.place_voxels));
  sections.push_back(out_section("kp.place", ElemType::kU32, 1, db.keypoint_place));
  sections.push_back(out_section("kp.x", ElemType::kF32, 1, db.keypoint_x));
  sections.push_back(out_section("kp.y", ElemType::kF32, 1, db.keypoint_y));
  sections.push_back(out_section("kp.z", ElemType::kF32, 1, db.keypoint_z));
  sections.push_back(out_section("kp.voxel", ElemType::kU32, 1, db.keypoint_voxel));
  sections.push_back(out_section("vx.x", ElemType::kF32, 1, db.voxel_x));
  sections.push_back(out_section("vx.y", ElemType::kF32, 1, db.voxel_y));
  sections.push_back(out_section("vx.z", ElemType::kF32, 1, db.voxel_z));
  sections.push_back(out_section("vx.intensity", ElemType::kF32, 1, db.voxel_intensity));
  sections.push_back(out_section("vx.nx", ElemType::kF32, 1, db.voxel_nx));
  sections.push_back(out_section("vx.ny", ElemType::kF32, 1, db.voxel_ny));
  sections.push_back(out_section("vx.nz", ElemType::kF32, 1, db.voxel_nz));
  for (const DescriptorSectionView& d : db.descriptors) {
    const auto dims = static_cast<uint32_t>(d.dims);
    OutSection values =
        out_section(std::string(kDescPrefix) + std::string(d.name), ElemType::kF32, dims, d.values);
    values.count = d.rows();  // also right when there are no rows
    sections.push_back(std::move(values));
    sections.push_back(
        out_section(std::string(kStatPrefix) + std::string(d.name), ElemType::kU8, 1, d.status));
  }

  const auto count = static_cast<uint32_t>(sections.size());
  std::vector<std::byte> head(kHeaderSize + std::size_t{count} * kEntrySize, std::byte{0});
  const std::span<std::byte> table = std::span(head).subspan(kHeaderSize);
  std::vector<uint64_t> offsets(sections.size());
  uint64_t cursor = head.size();
  for (std::size_t i = 0; i < sections.size(); ++i) {
    const OutSection& s = sections[i];
    offsets[i] = align_up(cursor);
    cursor = offsets[i] + s.size;
    const std::span<std::byte> e = table.subspan(i * kEntrySize, kEntrySize);
    std::memcpy(e.data() + kEName, s.name.data(), std::min(s.name.size(), kNameSize));
    store(e, kEType, static_cast<uint32_t>(s.type));
    store(e, kEWidth, s.width);
    store(e, kEOffset, offsets[i]);
    store(e, kESize, s.size);
    store(e, kECount, s.count);
    store(e, kECrc, crc_of(s.data, s.size));
  }
  const std::span<std::byte> header = std::span(head).first(kHeaderSize);
  std::memcpy(header.data() + kHMagic, kMagic.data(), kMagic.size());
  store(header, kHVersion, kPlaceDbFormatVersion);
  store(header, kHEndian, kEndianMarker);
  store(header, kHSectionCount, count);
  store(header, kHEntrySize, static_cast<uint32_t>(kEntrySize));
  store(header, kHTableOffset, uint64_t{kHeaderSize});
  store(header, kHFileSize, cursor);
  store(header, kHTableCrc, crc32c(table));
  store(header, kHHeaderCrc, crc32c(header.first(kHHeaderCrc)));

  std::filesystem::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid());
  Fd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
  if (fd.get() < 0) fail(path, "file", "cannot create " + tmp.string() + ": " + errno_text());
  try {
    write_all(fd.get(), head.data(), head.size(), path);
    uint64_t written = head.size();
    const std::array<char, kAlignment> zeros{};
    for (std::size_t i = 0; i < sections.size(); ++i) {
      write_all(fd.get(), zeros.data(), static_cast<std::size_t>(offsets[i] - written), path);
      write_all(fd.get(), sections[i].data, static_cast<std::size_t>(sections[i].size), path);
      written = offsets[i] + sections[i].size;
    }
    if (options.fsync && ::fsync(fd.get()) != 0) fail(path, "file", "fsync: " + errno_text());
    if (::close(fd.release()) != 0) fail(path, "file", "close: " + errno_text());
    if (::rename(tmp.c_str(), path.c_str()) != 0)
      fail(path, "file", "cannot rename " + tmp.string() + ": " + errno_text());
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  if (options.fsync) {
    const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
    Fd dir_fd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
    if (dir_fd.get() >= 0) (void)::fsync(dir_fd.get());  // best effort: the rename is done
  }
}

void write_place_db(const PlaceDb& db, const std::filesystem::path& path,
                    const PlaceDbWriteOptions& options) {
  write_place_db(db.view(), path, options);
}

// ---- Copying reader ----

PlaceDb read_place_db(const std::filesystem::path& path, const PlaceDbReadOptions& options) {
  uint64_t file_size = 0;
  const Fd fd = open_for_reading(path, &file_size);
  std::array<std::byte, kHeaderSize> header_bytes{};
  if (file_size >= kHeaderSize)
    pread_exact(fd.get(), header_bytes.data(), kHeaderSize, 0, "header", path);
  const Header h = parse_header(header_bytes, file_size, options.verify_checksums, path);
  if (file_size < h.table_end())
    fail(path, "section table",
         "truncated: " + std::to_string(h.section_count) + " entries need bytes [64, " +
             std::to_string(h.table_end()) + "), the file has " + std::to_string(file_size));
  std::vector<std::byte> table(h.table_end() - kHeaderSize);
  pread_exact(fd.get(), table.data(), table.size(), kHeaderSize, "section table", path);
  const std::vector<Entry> entries =
      parse_table(table, h, file_size, options.verify_checksums, path);
  const Layout layout = locate(entries, path);

  // Every section read straight into its destination (no second copy of the file in memory),
  // in file order with the padding before it, as the mapped reader checks them: both name the
  // same first damaged section.
  PlaceDb db;
  std::string meta;
  std::vector<void*> destination(entries.size(), nullptr);  // nullptr: unknown section
  auto bind = [&]<class T>(std::size_t entry, std::vector<T>& dst) {
    dst.resize(entries[entry].count * entries[entry].width);
    destination[entry] = dst.data();
  };
  meta.resize(entries[layout.fixed[0]].size);
  destination[layout.fixed[0]] = meta.data();
  bind(layout.fixed[1], db.place_id);
  bind(layout.fixed[2], db.place_center_t_ns);
  bind(layout.fixed[3], db.place_pose);
  bind(layout.fixed[4], db.place_keypoints);
  bind(layout.fixed[5], db.place_voxels);
  bind(layout.fixed[6], db.keypoint_place);
  bind(layout.fixed[7], db.keypoint_x);
  bind(layout.fixed[8], db.keypoint_y);
  bind(layout.fixed[9], db.keypoint_z);
  bind(layout.fixed[10], db.keypoint_voxel);
  bind(layout.fixed[11], db.voxel_x);
  bind(layout.fixed[12], db.voxel_y);
  bind(layout.fixed[13], db.voxel_z);
  bind(layout.fixed[14], db.voxel_intensity);
  bind(layout.fixed[15], db.voxel_nx);
  bind(layout.fixed[16], db.voxel_ny);
  bind(layout.fixed[17], db.voxel_nz);
  db.descriptors.resize(layout.descriptors.size());
  for (std::size_t d = 0; d < layout.descriptors.size(); ++d) {
    PlaceDbDescriptors& s = db.descriptors[d];
    s.name = layout.descriptors[d].name;
    s.dims = static_cast<int>(entries[layout.descriptors[d].desc].width);
    bind(layout.descriptors[d].desc, s.values);
    bind(layout.descriptors[d].stat, s.status);
  }
  std::vector<std::byte> other;  // unknown sections: read for the checksum, then dropped
  uint64_t previous_end = h.table_end();
  std::array<std::byte, kAlignment> padding{};
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const Entry& e = entries[i];
    // Padding is not covered by any checksum, so it must be zero.
    const uint64_t gap = e.offset - previous_end;  // < 64: parse_table checked the offsets
    pread_exact(fd.get(), padding.data(), gap, previous_end, e.name, path);
    check_padding_zero(std::span(padding).first(static_cast<std::size_t>(gap)), e, path);
    previous_end = e.offset + e.size;
    void* dst = destination[i];
    if (dst == nullptr) {
      if (!options.verify_checksums) continue;
      other.resize(e.size);
      dst = other.data();
    }
    pread_exact(fd.get(), dst, e.size, e.offset, e.name, path);
    if (options.verify_checksums)
      check_section_crc(e, {static_cast<const std::byte*>(dst), e.size}, path);
  }
  db.metadata = parse_metadata(meta, path);
  validate(db.view(), path);
  return db;
}

// ---- Memory-mapped reader ----

struct MappedPlaceDb::State {
  void* map = nullptr;
  std::size_t map_size = 0;
  uint32_t version = 0;
  PlaceDbMetadata metadata;
  std::vector<std::string> descriptor_names;  // the views' string_views point here
  std::vector<PlaceDbSectionInfo> sections;
  PlaceDbView view;

  State() = default;
  State(const State&) = delete;
  State& operator=(const State&) = delete;
  ~State() {
    if (map != nullptr) ::munmap(map, map_size);
  }
};

MappedPlaceDb::MappedPlaceDb(const std::filesystem::path& path, const PlaceDbReadOptions& options)
    : state_(std::make_unique<State>()) {
  uint64_t file_size = 0;
  const Fd fd = open_for_reading(path, &file_size);
  if (file_size < kHeaderSize) (void)parse_header({}, file_size, false, path);  // throws
  if (file_size > std::numeric_limits<std::size_t>::max()) fail(path, "file", "too large to map");
  // Verifying reads every page anyway: prefault them in one call instead of one fault per page.
  const int flags = MAP_PRIVATE | (options.verify_checksums ? MAP_POPULATE : 0);
  void* map = ::mmap(nullptr, static_cast<std::size_t>(file_size), PROT_READ, flags, fd.get(), 0);
  if (map == MAP_FAILED) fail(path, "file", "mmap failed: " + errno_text());
  state_->map = map;
  state_->map_size = static_cast<std::size_t>(file_size);
  const std::span<const std::byte> file(static_cast<const std::byte*>(map), state_->map_size);

  const Header h = parse_header(file.first(kHeaderSize), file_size, options.verify_checksums, path);
  state_->version = h.version;
  if (file_size < h.table_end())
    fail(path, "section table",
         "truncated: " + std::to_string(h.section_count) + " entries need bytes [64, " +
             std::to_string(h.table_end()) + "), the file has " + std::to_string(file_size));
  const std::vector<Entry> entries =
      parse_table(file.subspan(kHeaderSize, h.table_end() - kHeaderSize), h, file_size,
                  options.verify_checksums, path);
  const Layout layout = locate(entries, path);

  uint64_t previous_end = h.table_end();
  for (const Entry& e : entries) {
    check_padding_zero(file.subspan(previous_end, e.offset - previous_end), e, path);
    previous_end = e.offset + e.size;
    if (options.verify_checksums) check_section_crc(e, file.subspan(e.offset, e.size), path);
    state_->sections.push_back(
        {e.name, type_name(e.type), e.width, e.offset, e.size, e.count, e.crc});
  }

  // Offsets are 64-byte aligned in a page-aligned mapping, so every array is aligned for its type.
  auto array = [&]<class T>(const Entry& e, T* /*tag*/) {
    return std::span<const T>(reinterpret_cast<const T*>(file.data() + e.offset),
                              e.count * e.width);
  };
  auto fixed_array = [&]<class T>(std::size_t f, T* tag) {
    return array(entries[layout.fixed[f]], tag);
  };
  const Entry& meta = entries[layout.fixed[0]];
  state_->metadata =
      parse_metadata({reinterpret_cast<const char*>(file.data() + meta.offset), meta.size}, path);
  PlaceDbView& v = state_->view;
  v.metadata = state_->metadata;
  v.place_id = fixed_array(1, static_cast<uint32_t*>(nullptr));
  v.place_center_t_ns = fixed_array(2, static_cast<int64_t*>(nullptr));
  v.place_pose = fixed_array(3, static_cast<double*>(nullptr));
  v.place_keypoints = fixed_array(4, static_cast<uint64_t*>(nullptr));
  v.place_voxels = fixed_array(5, static_cast<uint64_t*>(nullptr));
  v.keypoint_place = fixed_array(6, static_cast<uint32_t*>(nullptr));
  v.keypoint_x = fixed_array(7, static_cast<float*>(nullptr));
  v.keypoint_y = fixed_array(8, static_cast<float*>(nullptr));
  v.keypoint_z = fixed_array(9, static_cast<float*>(nullptr));
  v.keypoint_voxel = fixed_array(10, static_cast<uint32_t*>(nullptr));
  v.voxel_x = fixed_array(11, static_cast<float*>(nullptr));
  v.voxel_y = fixed_array(12, static_cast<float*>(nullptr));
  v.voxel_z = fixed_array(13, static_cast<float*>(nullptr));
  v.voxel_intensity = fixed_array(14, static_cast<float*>(nullptr));
  v.voxel_nx = fixed_array(15, static_cast<float*>(nullptr));
  v.voxel_ny = fixed_array(16, static_cast<float*>(nullptr));
  v.voxel_nz = fixed_array(17, static_cast<float*>(nullptr));
  state_->descriptor_names.reserve(layout.descriptors.size());
  for (const Layout::Descriptor& d : layout.descriptors) {
    const std::string& name = state_->descriptor_names.emplace_back(d.name);
    const Entry& values = entries[d.desc];
    v.descriptors.push_back({name, static_cast<int>(values.width),
                             array(values, static_cast<float*>(nullptr)),
                             array(entries[d.stat], static_cast<uint8_t*>(nullptr))});
  }
  validate(v, path);
}

MappedPlaceDb::~MappedPlaceDb() = default;
MappedPlaceDb::MappedPlaceDb(MappedPlaceDb&&) noexcept = default;
MappedPlaceDb& MappedPlaceDb::operator=(MappedPlaceDb&&) noexcept = default;

const PlaceDbView& MappedPlaceDb::view() const noexcept { return state_->view; }
const std::vector<PlaceDbSectionInfo>& MappedPlaceDb::sections() const noexcept {
  return state_->sections;
}
uint64_t MappedPlaceDb::file_size() const noexcept { return state_->map_size; }
uint32_t MappedPlaceDb::format_version() const noexcept { return state_->version; }

}  // namespace ishot::localizer
