// ishot plot-map: a top-down picture of a place database (workflow/pictures.hpp).
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>

#include "localizer/place_db/place_db.hpp"
#include "tools/commands.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/pictures.hpp"

namespace ishot::tools {

void add_plot_map_command(CLI::App& app) {
  struct Options {
    std::string db, out;
    workflow::PictureConfig picture;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "plot-map",
      "Top-down picture (PNG) of a place database: its voxels shaded by intensity, keypoints, "
      "place centres with ids and the path through them, a scale bar in metres. Seen from above "
      "the places' sensors (their mean up axis). Exit code 2 on bad input");
  cmd->add_option("database", o->db, "Place database file (.ishotdb)")->required();
  cmd->add_option("--out", o->out, "PNG file")->required();
  cmd->add_option("--px-per-m", o->picture.px_per_m,
                  "Scale [px/m]; 0 = the longer side at about 900 px; lowered so that the longer "
                  "side stays within --max-side-px")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  cmd->add_option("--max-side-px", o->picture.max_side_px, "Longer side of the map area [px]")
      ->check(CLI::Range(100, 8000))
      ->capture_default_str();
  cmd->callback([o] {
    try {
      workflow::require_file(o->db, "database");
      const localizer::MappedPlaceDb db(o->db);
      const std::string name = std::filesystem::path(o->db).filename().string();
      workflow::write_map_picture(db.view(), o->out, "MAP " + name, o->picture);
      std::printf("plot-map: %s (%zu places)\n", o->out.c_str(), db.view().place_count());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "ishot plot-map: error: %s\n", e.what());
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace ishot::tools
