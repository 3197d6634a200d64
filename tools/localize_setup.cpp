#include "tools/localize_setup.hpp"

#include <CLI/CLI.hpp>

#include "config/intensity_lut_yaml.hpp"
#include "localizer/localize/model_voter.hpp"
#include "localizer/voting/voting_model_yaml.hpp"
#include "tools/map_inputs.hpp"

namespace ishot::tools {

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
    voter = std::make_unique<localizer::ModelVoter>(localizer::read_voting_model_yaml(model),
                                                    db.view(), voter_config);
  }
  localizer = std::make_unique<localizer::Localizer>(db.view(), features.features,
                                                     features.intensity, config, *voter, workers);
}

void add_localize_options(CLI::App& cmd, LocalizeOptions& o) {
  cmd.add_option("--xi", o.xi,
                 "Voting stops once a place's posterior exceeds this (paper: 0.15; with --model)")
      ->check(CLI::Range(0.001, 0.999))
      ->capture_default_str();
  cmd.add_option("--max-candidates", o.max_candidates,
                 "Verifications per scan, at most (places that fail are ruled out)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
}

std::optional<calib::IntensityLut> read_lut_for(const localizer::DbFeatures& f,
                                                const std::string& path) {
  if (path.empty()) {
    if (f.intensity == localizer::IntensityChannel::kCalibrated) {
      throw ToolInputError(
          "the map was built with ISHOT-C (calibrated intensity): pass --intensity intensity.yaml, "
          "the LUT the map was built with");
    }
    return std::nullopt;
  }
  require_file(path, "--intensity");
  return config::read_intensity_lut(path);
}

}  // namespace ishot::tools
