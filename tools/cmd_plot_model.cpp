// ishot plot-model: a fitted voting model (and optionally its training votes) as the paper's
// Fig. 4: vote distribution per tau range and distance (upper), empirical and fitted CDF (lower).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "config/voting_model_yaml.hpp"
#include "localizer/voting/model_plot.hpp"
#include "tools/commands.hpp"

namespace ishot::tools {

void add_plot_model_command(CLI::App& app) {
  struct Options {
    std::string model, votes, out;
    localizer::ModelPlotConfig plot;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "plot-model",
      "Plot a voting model like the paper's Fig. 4: votes per distance bin and tau range (upper), "
      "empirical and fitted CDF (lower)");
  cmd->add_option("model", o->model, "Voting model (YAML, from fit-model)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--votes", o->votes,
                  "Training votes CSV (tau,voted_x_m,...,truth_z_m); without it only the fitted "
                  "curves are drawn")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "Output PNG")->required();
  cmd->add_option("--width", o->plot.width_px, "Pixels")->default_val(o->plot.width_px);
  cmd->add_option("--panel-height", o->plot.panel_height_px, "Pixels per panel")
      ->default_val(o->plot.panel_height_px);
  cmd->add_option("--bin", o->plot.bin_m, "Distance bin of the upper panel, m")
      ->default_val(o->plot.bin_m);
  cmd->add_option("--pdf-max", o->plot.pdf_max_m, "Upper panel distance range, m")
      ->default_val(o->plot.pdf_max_m);
  cmd->callback([o] {
    const localizer::VotingModel model = config::read_voting_model_yaml(o->model);
    std::vector<localizer::TrainingVote> votes;
    if (!o->votes.empty()) votes = localizer::read_training_votes_csv(o->votes);
    localizer::write_voting_model_plot_png(o->out, model, votes, o->plot);
    std::printf("wrote %s (%zu tau bins, %zu votes)\n", o->out.c_str(), model.bins.size(),
                votes.size());
  });
}

}  // namespace ishot::tools
