#pragma once
// What `ishot localize`, `eval-localization` and `fit-model` share: the memory-mapped place
// database, the map's feature settings, the voter (the fitted model's, or plain vote counting
// without --model) and the Localizer over them. Setup errors throw (InputError,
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

namespace ishot::workflow {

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

// The library's LocalizerConfig with the vehicle's time budget (config::kVehicleTimeBudgetMs): what
// the CLI and the Python module start from (the library's own is unbounded).
[[nodiscard]] localizer::LocalizerConfig default_localizer_config();

// The accepted range of each localizer knob that `localize`, `eval-localization` and
// ishot.Localizer take, defined once: the CLI's options check them as they parse (CLI::Range),
// the Python module through check_localize_knobs.
struct KnobRange {
  double min, max;
};
namespace knobs {
inline constexpr KnobRange kXi{0.001, 0.999};
inline constexpr KnobRange kMaxCandidates{1, 1000};
inline constexpr KnobRange kTimeBudgetMs{0.0, 1e7};
inline constexpr KnobRange kMaxFreeSpaceViolation{0.0, 1.0};
inline constexpr KnobRange kMinWeakestConstraint{0.0, 1.0};
inline constexpr KnobRange kMaxSlack{0.0, 1e9};
inline constexpr KnobRange kCompetitors{0, 100};
inline constexpr KnobRange kSearchResidualM2{1e-4, 1.0};
inline constexpr KnobRange kSearchFitRatio{0.0, 100.0};
}  // namespace knobs
// Throws InputError "NAME must be MIN..MAX, got V" for the first knob out of its range, named as
// ishot.Localizer's arguments are (xi, max_candidates, time_budget_ms, max_free_space_violation,
// min_constraint, max_slack, competitors).
void check_localize_knobs(const localizer::LocalizerConfig& config, double xi);

// --intensity: the LUT, required when the map was built with ISHOT-C.
[[nodiscard]] std::optional<calib::IntensityLut> read_lut_for(const localizer::DbFeatures& f,
                                                              const std::string& path);

}  // namespace ishot::workflow
