#pragma once
// What `ishot localize`, `eval-localization` and `fit-model` share: the memory-mapped place
// database, the map's feature settings, the voter (the fitted model's, or plain vote counting
// without --model) and the Localizer over them. Setup errors throw (ToolInputError,
// PlaceDbError, VotingModelError) with the file named.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "calib/intensity_lut.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/place_db/place_db.hpp"
#include "localizer/voting/voter.hpp"

namespace CLI {
class App;
}  // namespace CLI

namespace ishot::tools {

struct LocalizeSetup {
  // `model` empty: CountingVoter (no early decision). `lut` needed when the map is ISHOT-C.
  LocalizeSetup(const std::filesystem::path& db, const std::string& model,
                const localizer::LocalizerConfig& config, int workers,
                const localizer::VoterConfig& voter_config = {});

  localizer::MappedPlaceDb db;
  localizer::DbFeatures features;
  std::unique_ptr<localizer::PlaceVoter> voter;
  std::unique_ptr<localizer::Localizer> localizer;
};

// The library's LocalizerConfig with the CLI's one difference: the vehicle's time budget.
[[nodiscard]] localizer::LocalizerConfig cli_localizer_config();

// The localizer knobs that `localize` and `eval-localization` share, and their options
// (--xi, --max-candidates, with range checks and the defaults shown in --help).
struct LocalizeOptions {
  // The verification knobs below write into it; its time budget starts at the vehicle's
  // default (config::LocalizeKnobs), the library's is unbounded.
  localizer::LocalizerConfig config = cli_localizer_config();
  double xi = localizer::VoterConfig{}.xi;
};
void add_localize_options(CLI::App& cmd, LocalizeOptions& o);

// --intensity: the LUT, required when the map was built with ISHOT-C.
[[nodiscard]] std::optional<calib::IntensityLut> read_lut_for(const localizer::DbFeatures& f,
                                                              const std::string& path);

}  // namespace ishot::tools
