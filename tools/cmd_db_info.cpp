// ishot db-info: what a place database holds, after checking every section (docs/place-db.md).
#include <cinttypes>
#include <cstdio>
#include <exception>
#include <memory>
#include <string>

#include "localizer/place_db/place_db.hpp"
#include "tools/commands.hpp"
#include "workflow/reports.hpp"

namespace ishot::tools {
namespace {

struct DbInfoOptions {
  std::string path;
  bool json = false;
  bool sections = false;
};

void print_text(const DbInfoOptions& o, const localizer::MappedPlaceDb& db) {
  const localizer::PlaceDbView& v = db.view();
  const workflow::KeypointSpread k = workflow::keypoint_spread(v);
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
        std::puts(workflow::place_db_json(db, o->path).c_str());
      else
        print_text(*o, db);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "ishot db-info: error: %s\n", e.what());
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace ishot::tools
