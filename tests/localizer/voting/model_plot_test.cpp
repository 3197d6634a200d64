// Training-vote CSV round trip and refusal; the Fig. 4 picture is written with both panels.
#include "localizer/voting/model_plot.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "report/png.hpp"

namespace ishot::localizer {
namespace {

std::filesystem::path temp(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("model_plot_test_" + std::to_string(::getpid()) + "_" + name);
}

std::vector<TrainingVote> some_votes() {
  std::vector<TrainingVote> v;
  for (int i = 0; i < 300; ++i) {
    TrainingVote t;
    t.tau = 0.3 + 0.0023 * i;
    t.truth_m = Eigen::Vector3d(10.0 * i, -2.5, 0.25);
    t.voted_place_m = t.truth_m + Eigen::Vector3d(0.5 * (i % 40), 0.1 * (i % 7), 0.0);
    v.push_back(t);
  }
  return v;
}

VotingModel model() {
  VotingModel m;
  m.d_max_m = 100.0;
  for (const double e : kPaperTauEdges) {
    m.bins.push_back(VotingBin{.tau_max = e, .lambda = 0.7, .sigma_m = 8.0});
  }
  return m;
}

TEST(TrainingVotesCsv, RoundTripAndRefusal) {
  const auto votes = some_votes();
  const auto path = temp("votes.csv");
  write_training_votes_csv(path, votes);
  const auto back = read_training_votes_csv(path);
  ASSERT_EQ(back.size(), votes.size());
  for (std::size_t i = 0; i < votes.size(); ++i) {
    EXPECT_NEAR(back[i].tau, votes[i].tau, 1e-8);
    EXPECT_LT((back[i].voted_place_m - votes[i].voted_place_m).norm(), 1e-5);
    EXPECT_LT((back[i].truth_m - votes[i].truth_m).norm(), 1e-5);
  }
  const auto expect_refused = [&](const std::string& text, const std::string& needle) {
    std::ofstream(path) << text;
    try {
      (void)read_training_votes_csv(path);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const VotingModelError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string header = "tau,voted_x_m,voted_y_m,voted_z_m,truth_x_m,truth_y_m,truth_z_m\n";
  expect_refused("tau,d\n0.5,3\n", ":1:");
  expect_refused(header + "0.5,1,2,3,4,5,6\n0.5,1,2,3,4,5\n", ":3:");
  expect_refused(header + "0.5,1,2,3,4,5,6,7\n", ":2:");
  expect_refused(header + "0.5,1,2,x,4,5,6\n", ":2:");
  expect_refused(header + "nan,1,2,3,4,5,6\n", ":2:");
  std::filesystem::remove(path);
  EXPECT_THROW((void)read_training_votes_csv(path), VotingModelError);
}

TEST(ModelPlot, WritesBothPanels) {
  const auto path = temp("fig4.png");
  ModelPlotConfig config;
  write_voting_model_plot_png(path, model(), some_votes(), config);
  const report::Image image = report::read_png(path);
  EXPECT_EQ(image.width(), config.width_px);
  EXPECT_EQ(image.height(), 2 * config.panel_height_px);
  // Both panels hold non-white pixels (curves, frames).
  int ink[2] = {0, 0};
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const report::Rgb c = image.get(x, y);
      if (c != report::Rgb{255, 255, 255}) ++ink[y < config.panel_height_px ? 0 : 1];
    }
  }
  EXPECT_GT(ink[0], 1000);
  EXPECT_GT(ink[1], 1000);
  write_voting_model_plot_png(path, model(), {}, config);  // model only
  std::filesystem::remove(path);
  config.bin_m = 0.0;
  EXPECT_THROW(write_voting_model_plot_png(path, model(), {}, config), VotingModelError);
}

}  // namespace
}  // namespace ishot::localizer
