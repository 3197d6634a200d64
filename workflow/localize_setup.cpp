#include "workflow/localize_setup.hpp"

#include <map>
#include <sstream>
#include <string>

#include "config/intensity_lut_yaml.hpp"
#include "config/vehicle_config.hpp"
#include "config/voting_model_yaml.hpp"
#include "localizer/localize/model_voter.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::workflow {

LocalizeSetup::LocalizeSetup(const std::filesystem::path& db_path, const std::string& model,
                             const localizer::LocalizerConfig& config, int workers,
                             const localizer::VoterConfig& voter_config)
    : db((require_file(db_path, "--db"), db_path)),
      features(localizer::feature_config_from_db(db.view())) {
  if (model.empty()) {
    voter = std::make_unique<localizer::CountingVoter>(localizer::keypoints_per_place(db.view()),
                                                       localizer::CountingVoterConfig{});
  } else {
    require_file(model, "--model");
    voter = std::make_unique<localizer::ModelVoter>(config::read_voting_model_yaml(model),
                                                    db.view(), voter_config);
  }
  localizer = std::make_unique<localizer::Localizer>(db.view(), features.features,
                                                     features.intensity, config, *voter, workers);
}

localizer::LocalizerConfig default_localizer_config() {
  localizer::LocalizerConfig c;
  c.time_budget_ms = config::kVehicleTimeBudgetMs;
  return c;
}

void check_localize_knobs(const localizer::LocalizerConfig& c, double xi) {
  const auto check = [](const char* name, double v, const KnobRange& r) {
    if (!(v >= r.min && v <= r.max)) {  // NaN fails too
      std::ostringstream m;
      m << name << " must be " << r.min << ".." << r.max << ", got " << v;
      throw InputError(m.str());
    }
  };
  check("xi", xi, knobs::kXi);
  check("max_candidates", c.max_candidates, knobs::kMaxCandidates);
  check("time_budget_ms", c.time_budget_ms, knobs::kTimeBudgetMs);
  check("max_free_space_violation", c.max_free_space_violation, knobs::kMaxFreeSpaceViolation);
  check("min_constraint", c.min_weakest_constraint, knobs::kMinWeakestConstraint);
  check("max_slack", c.max_slack, knobs::kMaxSlack);
  check("competitors", c.uniqueness.competitors, knobs::kCompetitors);
}

std::optional<calib::IntensityLut> read_lut_for(const localizer::DbFeatures& f,
                                                const std::string& path) {
  if (path.empty()) {
    if (f.intensity == localizer::IntensityChannel::kCalibrated) {
      throw InputError(
          "the map was built with ISHOT-C (calibrated intensity): pass --intensity intensity.yaml, "
          "the LUT the map was built with");
    }
    return std::nullopt;
  }
  require_file(path, "--intensity");
  return config::read_intensity_lut(path);
}

}  // namespace ishot::workflow
