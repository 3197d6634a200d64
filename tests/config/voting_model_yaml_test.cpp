// The voting model file: exact round trip, and refusal of bad files with the key named.
#include "config/voting_model_yaml.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

namespace ishot::localizer {
namespace {

using namespace ishot::config;

VotingModel sample_model() {
  VotingModel m;
  m.descriptor = "ishot-c";
  m.d_max_m = 410.0;
  const double lambda[6] = {0.98, 0.95, 0.9, 0.84118178358366, 0.6, 1.0 / 3.0};
  for (int k = 0; k < 6; ++k) {
    m.bins.push_back(VotingBin{.tau_max = kPaperTauEdges[k],
                               .lambda = lambda[k],
                               .sigma_m = 5.0 + 1.1 * k,
                               .votes = static_cast<uint64_t>(100 * k),
                               .cdf_rms_error = 0.0127 / (k + 1)});
  }
  return m;
}

void expect_same(const VotingModel& a, const VotingModel& b) {
  EXPECT_EQ(a.descriptor, b.descriptor);
  EXPECT_EQ(a.d_max_m, b.d_max_m);
  ASSERT_EQ(a.bins.size(), b.bins.size());
  for (std::size_t k = 0; k < a.bins.size(); ++k) {
    // Bit for bit: the shortest round-trip text (std::to_chars) reads back exactly.
    EXPECT_EQ(std::memcmp(&a.bins[k].tau_max, &b.bins[k].tau_max, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&a.bins[k].lambda, &b.bins[k].lambda, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&a.bins[k].sigma_m, &b.bins[k].sigma_m, sizeof(double)), 0);
    EXPECT_EQ(a.bins[k].votes, b.bins[k].votes);
    EXPECT_EQ(a.bins[k].cdf_rms_error, b.bins[k].cdf_rms_error);
  }
}

TEST(VotingModelYaml, RoundTripThroughAFile) {
  const VotingModel m = sample_model();
  const auto path = std::filesystem::temp_directory_path() /
                    ("voting_model_yaml_test_" + std::to_string(::getpid()) + ".yaml");
  write_voting_model_yaml(path, m);
  expect_same(read_voting_model_yaml(path), m);
  std::filesystem::remove(path);
  EXPECT_THROW((void)read_voting_model_yaml(path), VotingModelError);
}

std::string good_text() { return format_voting_model_yaml(sample_model()); }

// Parses `text` and expects a VotingModelError whose message contains `needle`.
void expect_refused(const std::string& text, const std::string& needle) {
  try {
    (void)parse_voting_model_yaml(text, "model.yaml");
    ADD_FAILURE() << "accepted a bad file; expected an error naming '" << needle << "'";
  } catch (const VotingModelError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("model.yaml"), std::string::npos) << e.what();
  }
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(VotingModelYaml, RefusesBadFilesNamingTheKey) {
  const std::string good = good_text();
  EXPECT_NO_THROW((void)parse_voting_model_yaml(good, "model.yaml"));
  expect_refused("format: [", "not valid YAML");
  expect_refused(good + "extra: 1\n", "unknown key 'extra'");
  expect_refused(replaced(good, "format: ishot-voting-model", "format: ishot-mount"), "format");
  expect_refused(replaced(good, "version: 1", "version: 2"), "version");
  expect_refused(replaced(good, "d_max_m: 410", "d_max_m: -4"), "d_max_m");
  expect_refused(replaced(good, "d_max_m: 410", "d_max_m: .nan"), "d_max_m");
  expect_refused(replaced(good, "d_max_m: 410", "d_max_m: far"), "d_max_m");
  expect_refused(replaced(good, "lambda: 0.98", "lambda: 1.2"), "bins[0].lambda");
  expect_refused(replaced(good, "sigma_m: 5,", "sigma_m: 0,"), "bins[0].sigma_m");
  expect_refused(replaced(good, "votes: 100,", "votes: -3,"), "bins[1].votes");
  expect_refused(replaced(good, "tau_max: 0.707", "tau_max: 0.4"), "bins.tau_max[1]");
  expect_refused(replaced(good, "tau_max: 1,", "tau_max: 0.99,"), "last tau edge");
  expect_refused(replaced(good, "cdf_rms_error: 0.0127}", "cdf_rms_error: 0.0127, k: 1}"),
                 "bins[0]: unknown key 'k'");
  expect_refused(replaced(good, ", cdf_rms_error: 0.0127}", "}"), "missing key 'cdf_rms_error'");
  expect_refused(replaced(good, "descriptor: ishot-c", "descriptor: 'ISHOT C'"), "descriptor");
  expect_refused(replaced(good, "descriptor: ishot-c\n", ""), "missing key 'descriptor'");
  expect_refused(
      "format: ishot-voting-model\nversion: 1\ndescriptor: ishot\nd_max_m: 1\nbins: []\n", "bins");
}

}  // namespace
}  // namespace ishot::localizer
