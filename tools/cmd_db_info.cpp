// ishot db-info: what a place database holds, after checking every section (docs/place-db.md).
#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <exception>
#include <memory>
#include <string>

#include "localizer/place_db/place_db.hpp"
#include "tools/commands.hpp"
#include "tools/replay_options.hpp"

namespace ishot::tools {
namespace {

struct DbInfoOptions {
  std::string path;
  bool json = false;
  bool sections = false;
};

struct KeypointStats {
  uint64_t min = 0, max = 0;
  double mean = 0.0;
};

KeypointStats keypoints_per_place(const localizer::PlaceDbView& v) {
  KeypointStats s;
  if (v.place_count() == 0) return s;
  s.min = UINT64_MAX;
  for (std::size_t p = 0; p < v.place_count(); ++p) {
    s.min = std::min(s.min, v.keypoint_count(p));
    s.max = std::max(s.max, v.keypoint_count(p));
  }
  s.mean = static_cast<double>(v.keypoint_count()) / static_cast<double>(v.place_count());
  return s;
}

void print_text(const DbInfoOptions& o, const localizer::MappedPlaceDb& db) {
  const localizer::PlaceDbView& v = db.view();
  const KeypointStats k = keypoints_per_place(v);
  std::printf("file             %s\n", o.path.c_str());
  std::printf("size             %" PRIu64 " bytes (%.1f MB), format version %u\n", db.file_size(),
              static_cast<double>(db.file_size()) / 1e6, db.format_version());
  std::printf("places           %zu\n", v.place_count());
  std::printf("keypoints        %zu (per place: mean %.1f, min %" PRIu64 ", max %" PRIu64 ")\n",
              v.keypoint_count(), k.mean, k.min, k.max);
  std::printf("voxels           %zu\n", v.voxel_count());
  if (v.descriptors.empty()) std::printf("descriptors      none\n");
  for (std::size_t d = 0; d < v.descriptors.size(); ++d) {
    const localizer::DescriptorSectionView& s = v.descriptors[d];
    std::printf("%s%-8s %5d dims, %zu rows, %zu ok\n",
                d == 0 ? "descriptors      " : "                 ", std::string(s.name).c_str(),
                s.dims, s.rows(), s.count_ok());
  }
  std::printf("checksums        ok: %zu sections verified (CRC-32C), spans consistent\n",
              db.sections().size());
  if (v.metadata.empty()) std::printf("metadata         none\n");
  for (std::size_t m = 0; m < v.metadata.size(); ++m) {
    std::printf("%s%s = %s\n", m == 0 ? "metadata         " : "                 ",
                v.metadata[m].first.c_str(), v.metadata[m].second.c_str());
  }
  if (!o.sections) return;
  std::printf("sections         %-16s %-5s %6s %14s %14s %12s %s\n", "name", "type", "width",
              "offset", "bytes", "count", "crc32c");
  for (const localizer::PlaceDbSectionInfo& s : db.sections()) {
    std::printf("                 %-16s %-5s %6u %14" PRIu64 " %14" PRIu64 " %12" PRIu64
                " 0x%08X\n",
                s.name.c_str(), s.type.c_str(), s.width, s.offset, s.size, s.count, s.crc32c);
  }
}

void print_json(const DbInfoOptions& o, const localizer::MappedPlaceDb& db) {
  const localizer::PlaceDbView& v = db.view();
  const KeypointStats k = keypoints_per_place(v);
  std::string j = "{\"file\": " + json_string(o.path) +
                  ", \"file_size\": " + std::to_string(db.file_size()) +
                  ", \"format_version\": " + std::to_string(db.format_version()) +
                  ", \"places\": " + std::to_string(v.place_count()) +
                  ", \"keypoints\": " + std::to_string(v.keypoint_count()) +
                  ", \"keypoints_per_place\": {\"min\": " + std::to_string(k.min) +
                  ", \"max\": " + std::to_string(k.max) + ", \"mean\": ";
  char mean[32];
  std::snprintf(mean, sizeof(mean), "%.3f", k.mean);
  j += std::string(mean) + "}, \"voxels\": " + std::to_string(v.voxel_count()) +
       ", \"descriptors\": [";
  for (std::size_t d = 0; d < v.descriptors.size(); ++d) {
    const localizer::DescriptorSectionView& s = v.descriptors[d];
    j += std::string(d == 0 ? "" : ", ") + "{\"name\": " + json_string(std::string(s.name)) +
         ", \"dims\": " + std::to_string(s.dims) + ", \"rows\": " + std::to_string(s.rows()) +
         ", \"ok_rows\": " + std::to_string(s.count_ok()) + "}";
  }
  j += "], \"metadata\": {";
  for (std::size_t m = 0; m < v.metadata.size(); ++m) {
    j += std::string(m == 0 ? "" : ", ") + json_string(v.metadata[m].first) + ": " +
         json_string(v.metadata[m].second);
  }
  j += "}, \"checksums\": \"ok\", \"sections\": [";
  for (std::size_t i = 0; i < db.sections().size(); ++i) {
    const localizer::PlaceDbSectionInfo& s = db.sections()[i];
    char crc[16];
    std::snprintf(crc, sizeof(crc), "0x%08X", s.crc32c);
    j += std::string(i == 0 ? "" : ", ") + "{\"name\": " + json_string(s.name) +
         ", \"type\": " + json_string(s.type) + ", \"width\": " + std::to_string(s.width) +
         ", \"offset\": " + std::to_string(s.offset) + ", \"size\": " + std::to_string(s.size) +
         ", \"count\": " + std::to_string(s.count) + ", \"crc32c\": \"" + crc + "\"}";
  }
  j += "]}\n";
  std::fputs(j.c_str(), stdout);
}

}  // namespace

void add_db_info_command(CLI::App& app) {
  auto o = std::make_shared<DbInfoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "db-info",
      "Check and summarise a place database (ishot build-map --out): places, keypoints, voxels, "
      "descriptor sections (dims, rows, ok rows), file size, creation metadata. Every section's "
      "CRC-32C and every count and span are verified; a damaged file exits with code 2 and a "
      "message naming the damaged section");
  cmd->add_option("database", o->path, "Place database file (.ishotdb)")->required();
  cmd->add_flag("--json", o->json,
                "Print one JSON object: file, file_size, format_version, places, keypoints, "
                "keypoints_per_place, voxels, descriptors [{name, dims, rows, ok_rows}], "
                "metadata, checksums, sections");
  cmd->add_flag("--sections", o->sections, "Also list the section table (text output)");
  cmd->callback([o] {
    try {
      const localizer::MappedPlaceDb db(o->path);
      if (o->json)
        print_json(*o, db);
      else
        print_text(*o, db);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "ishot db-info: error: %s\n", e.what());
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace ishot::tools
