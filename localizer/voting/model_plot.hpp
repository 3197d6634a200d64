#pragma once
// The paper's Fig. 4 for a fitted voting model: (upper) the distribution of training votes over
// the distance d between voted place and true position, per tau bin, as the fraction of all votes
// in each bin_m-wide distance bin up to pdf_max_m; (lower) the empirical CDF of each tau bin
// (markers) and the fitted mixture CDF (lines) up to d_max. Without votes only the fitted curves
// are drawn. One PNG, the two panels stacked. Votes CSV (written by fit-model):
//   tau,voted_x_m,voted_y_m,voted_z_m,truth_x_m,truth_y_m,truth_z_m   (world frame, one vote a
//   line)
// Setup-time code: allocates; throws VotingModelError (bad CSV, config) or report errors.
#include <filesystem>
#include <span>
#include <vector>

#include "localizer/voting/voting_model.hpp"

namespace ishot::localizer {

void write_training_votes_csv(const std::filesystem::path& path,
                              std::span<const TrainingVote> votes);
// Strict: the header line above, 7 finite numbers a line; errors name the file and the line.
[[nodiscard]] std::vector<TrainingVote> read_training_votes_csv(const std::filesystem::path& path);

struct ModelPlotConfig {
  int width_px = 900;
  int panel_height_px = 420;  // each of the two panels
  double bin_m = 5.0;         // histogram bin width of the upper panel (the paper: 5 m)
  double pdf_max_m = 50.0;    // upper panel x range (the paper: 50 m, the flat tail omitted)
};

void write_voting_model_plot_png(const std::filesystem::path& path, const VotingModel& model,
                                 std::span<const TrainingVote> votes,
                                 const ModelPlotConfig& config = {});

}  // namespace ishot::localizer
