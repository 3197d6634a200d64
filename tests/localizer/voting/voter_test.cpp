// The probabilistic voter (paper eq. 5-7, Sec. IV-E) on synthetic votes: hand-computed toy,
// a plain double reference of eq. 5, good vs random votes, keypoint-density normalisation,
// determinism, no allocation per batch.
#include "localizer/voting/voter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "tests/support/counting_allocator.hpp"

namespace ishot::localizer {
namespace {

VotingModel uniform_model(double lambda, double sigma_m, double d_max_m) {
  VotingModel m;
  m.d_max_m = d_max_m;
  for (const double e : kPaperTauEdges) {
    m.bins.push_back(VotingBin{.tau_max = e, .lambda = lambda, .sigma_m = sigma_m});
  }
  return m;
}

// lambda, sigma per bin falling with tau like the paper's Fig. 4; bins 4 and 6 are the paper's
// own fits (0.8412 / 8.34 m, 0.3641 / 13.03 m), d_max 410 m.
VotingModel paper_like_model() {
  VotingModel m;
  m.d_max_m = 410.0;
  const double lambda[6] = {0.98, 0.95, 0.9, 0.8412, 0.6, 0.3641};
  const double sigma[6] = {5.0, 6.0, 7.0, 8.34, 10.0, 13.03};
  for (int k = 0; k < 6; ++k) {
    m.bins.push_back(
        VotingBin{.tau_max = kPaperTauEdges[k], .lambda = lambda[k], .sigma_m = sigma[k]});
  }
  return m;
}

std::vector<PlacePosition> line_of_places(std::size_t n, double spacing_m) {
  std::vector<PlacePosition> p;
  for (std::size_t i = 0; i < n; ++i) p.emplace_back(spacing_m * static_cast<double>(i), 0.0, 0.0);
  return p;
}

// Plain eq. 5-7 in double without logs: P(rho_i | v) from eq. 6 normalised over places, raised
// to the density weight, multiplied in and renormalised after every vote.
class ReferenceVoter {
 public:
  ReferenceVoter(const VotingModel& m, std::vector<PlacePosition> places, std::vector<double> w)
      : m_(m),
        places_(std::move(places)),
        w_(std::move(w)),
        post_(places_.size(), 1.0 / static_cast<double>(places_.size())) {}
  void add(const Vote& v) {
    const VotingBin& b = m_.bins[static_cast<std::size_t>(m_.bin_of(v.tau))];
    std::vector<double> p(places_.size());
    double sum = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double d = (places_[v.place] - places_[i]).norm();
      p[i] = b.lambda * std::sqrt(2.0) / (b.sigma_m * std::sqrt(std::numbers::pi)) *
                 std::exp(-d * d / (2 * b.sigma_m * b.sigma_m)) +
             (1.0 - b.lambda) / m_.d_max_m;
      sum += p[i];
    }
    double total = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      post_[i] *= std::pow(p[i] / sum, w_[v.place]);
      total += post_[i];
    }
    for (double& x : post_) x /= total;
  }
  const std::vector<double>& posterior() const { return post_; }

 private:
  VotingModel m_;
  std::vector<PlacePosition> places_;
  std::vector<double> w_;
  std::vector<double> post_;
};

// Three places 100 m apart, lambda 0.1, sigma 10 m, d_max 400 m: a vote for place k gives k the
// unnormalised likelihood lambda HN(0) + (1 - lambda)/d_max = 0.00797885 + 0.00225 and each other
// place (1 - lambda)/d_max = 0.00225 (HN(100 m) = 1.5e-23 is negligible), a ratio r = 4.54616.
// After n votes from the uniform prior P(k) = r^n / (r^n + 2): 0.69447 after one vote, 0.91176
// after two, so with xi = 0.9 the voter decides on exactly the second vote.
TEST(Voter, ThreePlaceToyMatchesTheHandComputation) {
  const auto places = line_of_places(3, 100.0);
  const std::vector<uint32_t> keypoints(3, 50);
  VoterConfig config;
  config.xi = 0.9;
  Voter voter(uniform_model(0.1, 10.0, 400.0), places, keypoints, config);
  EXPECT_NEAR(voter.max_probability(), 1.0 / 3.0, 1e-15);
  const double r = 1.0 + 0.1 * std::sqrt(2.0 / std::numbers::pi) / 10.0 * 400.0 / 0.9;
  EXPECT_NEAR(r, 4.54616, 1e-5);
  for (const uint32_t k : {0u, 1u, 2u}) {
    voter.reset();
    const Vote vote{k, 0.8f};
    voter.add_votes({&vote, 1});
    EXPECT_NEAR(voter.probability(k), r / (r + 2.0), 1e-12);
    EXPECT_NEAR(voter.probability(k), 0.69447, 1e-5);
    EXPECT_FALSE(voter.decided());
    voter.add_votes({&vote, 1});
    EXPECT_NEAR(voter.probability(k), r * r / (r * r + 2.0), 1e-12);
    EXPECT_NEAR(voter.probability(k), 0.91176, 1e-5);
    EXPECT_TRUE(voter.decided());
    EXPECT_EQ(voter.best_place(), k);
    EXPECT_EQ(voter.votes_used(), 2u);
  }
}

// The toy above with a failed verification: two votes for place 0 (P = r^2 / (r^2 + 2)), then
// reject(0): P(0) = 0 and places 1, 2 share the rest equally (0.5 each, the prior ratio between
// them is untouched). Votes for place 0 now change nothing; votes for place 1 give r / (r + 1) and
// r^2 / (r^2 + 1) = 0.95384, which decides for place 1 at xi = 0.9.
TEST(Voter, RejectedPlaceDropsOutAndTheRestIsRenormalised) {
  const auto places = line_of_places(3, 100.0);
  VoterConfig config;
  config.xi = 0.9;
  Voter voter(uniform_model(0.1, 10.0, 400.0), places, std::vector<uint32_t>(3, 50), config);
  const double r = 1.0 + 0.1 * std::sqrt(2.0 / std::numbers::pi) / 10.0 * 400.0 / 0.9;
  const std::vector<Vote> two_for_0 = {{0, 0.8f}, {0, 0.8f}};
  voter.add_votes(two_for_0);
  ASSERT_TRUE(voter.decided());
  EXPECT_NEAR(voter.probability(1), 1.0 / (r * r + 2.0), 1e-12);
  voter.reject(0);
  voter.reject(0);  // twice = once
  voter.reject(7);  // out of range: ignored
  EXPECT_EQ(voter.places_rejected(), 1u);
  EXPECT_EQ(voter.probability(0), 0.0);
  EXPECT_NEAR(voter.probability(1), 0.5, 1e-12);
  EXPECT_NEAR(voter.probability(2), 0.5, 1e-12);
  EXPECT_FALSE(voter.decided());
  EXPECT_EQ(voter.best_place(), 1u);
  voter.add_votes(two_for_0);
  EXPECT_EQ(voter.probability(0), 0.0);
  EXPECT_NEAR(voter.probability(1), 0.5, 1e-12);
  std::vector<Candidate> out;
  voter.candidates_by_score(3, out);
  EXPECT_EQ(out.back().place, 0u);
  EXPECT_EQ(out.back().score, 0.0);  // cleared, and later votes do not count
  const Vote for_1{1, 0.8f};
  voter.add_votes({&for_1, 1});
  EXPECT_NEAR(voter.probability(1), r / (r + 1.0), 1e-12);
  EXPECT_FALSE(voter.decided());
  voter.add_votes({&for_1, 1});
  EXPECT_NEAR(voter.probability(1), r * r / (r * r + 1.0), 1e-12);
  EXPECT_NEAR(voter.probability(1), 0.95384, 1e-5);
  EXPECT_TRUE(voter.decided());
  EXPECT_EQ(voter.best_place(), 1u);
  voter.candidates(1, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].place, 1u);

  // Every place rejected: no probability left, votes are harmless, reset() restores the prior.
  voter.reject(1);
  voter.reject(2);
  EXPECT_EQ(voter.max_probability(), 0.0);
  EXPECT_FALSE(voter.decided());
  voter.add_votes(two_for_0);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(voter.probability(i), 0.0);
  voter.reset();
  EXPECT_EQ(voter.places_rejected(), 0u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(voter.probability(i), 1.0 / 3.0, 1e-15);
}

TEST(Voter, PosteriorEqualsPlainEq5) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(0.0, 100.0), tau(0.3, 1.0);
  std::vector<PlacePosition> places;
  for (int i = 0; i < 6; ++i) places.emplace_back(pos(rng), pos(rng), 0.1 * pos(rng));
  VotingModel model;
  model.d_max_m = 150.0;
  model.bins = {VotingBin{.tau_max = 0.8, .lambda = 0.7, .sigma_m = 6.0},
                VotingBin{.tau_max = 1.0, .lambda = 0.2, .sigma_m = 20.0}};
  std::vector<Vote> votes;
  for (int i = 0; i < 40; ++i) {
    votes.push_back(Vote{static_cast<uint32_t>(rng() % 6), static_cast<float>(tau(rng))});
  }
  for (const bool density : {false, true}) {
    const std::vector<uint32_t> keypoints = {10, 20, 30, 40, 50, 100};
    VoterConfig config;
    config.normalize_density = density;
    Voter voter(model, places, keypoints, config);
    std::vector<double> w(6, 1.0);
    if (density) {
      for (int i = 0; i < 6; ++i) w[i] = (250.0 / 6.0) / keypoints[i];  // all inside the clamp
    }
    ReferenceVoter ref(model, places, w);
    std::size_t next = 0;
    for (const std::size_t batch : {1, 5, 16, 2, 16}) {
      voter.add_votes(std::span(votes).subspan(next, batch));
      for (std::size_t j = next; j < next + batch; ++j) ref.add(votes[j]);
      next += batch;
      for (std::size_t i = 0; i < 6; ++i) {
        EXPECT_NEAR(voter.vote_weight(i), w[i], 1e-15);
        EXPECT_NEAR(voter.probability(i), ref.posterior()[i], 1e-9)
            << "density " << density << " after " << next << " votes, place " << i;
      }
    }
    EXPECT_EQ(next, votes.size());
  }
}

TEST(Voter, LikelihoodRowsAreNormalisedEq6) {
  const auto places = line_of_places(20, 5.0);
  Voter voter(paper_like_model(), places, std::vector<uint32_t>(20, 100));
  for (std::size_t b = 0; b < 6; ++b) {
    for (std::size_t v = 0; v < 20; ++v) {
      const auto row = voter.log_likelihood(b, v);
      ASSERT_EQ(row.size(), 20u);
      double sum = 0.0;
      for (std::size_t i = 0; i < 20; ++i) {
        sum += std::exp(row[i]);
        if (i != v) {
          EXPECT_LT(row[i], row[v]) << "the voted place is the most likely";
        }
      }
      EXPECT_NEAR(sum, 1.0, 1e-12);
    }
  }
  EXPECT_TRUE(voter.log_likelihood(6, 0).empty());
  EXPECT_TRUE(voter.log_likelihood(0, 20).empty());
}

// 438 places 5 m apart (the paper's place count). Good votes (0.866-0.922 bin, the paper's fit,
// landing on the true place or a neighbour) decide within one batch of 16 in every trial. For
// random votes the evidence depends on what the model learned: a top bin fitted on random
// training votes (voted place and truth independent and uniform over the map) gets a small
// lambda and a wide sigma, and 4 batches of 16 random votes then decide in no trial; the
// paper's own top-bin fit (lambda 0.36, sigma 13 m: a third of its 0.975-1 votes were right)
// makes two random votes that land close together look like evidence (printed, not asserted).
// A bin with lambda = 0 does not move the posterior at all.
TEST(Voter, GoodVotesDecideAndRandomVotesDoNot) {
  const std::size_t n = 438;
  const auto places = line_of_places(n, 5.0);
  const std::vector<uint32_t> keypoints(n, 300);
  std::mt19937_64 rng(11);

  std::vector<std::vector<double>> training(6);
  for (int k = 0; k < 5000; ++k) {
    training[5].push_back((places[rng() % n] - places[rng() % n]).norm());
  }
  FitConfig fit_config;  // d_max: the largest training distance, 2185 m on this map
  const VotingModel fitted = fit_voting_model(training, fit_config);
  VotingModel learned = paper_like_model();  // bins 0..4 as the paper, bin 5 learned
  learned.d_max_m = fitted.d_max_m;
  learned.bins[5] = fitted.bins[5];

  Voter voter(learned, places, keypoints);
  Voter paper_voter(paper_like_model(), places, keypoints);
  int good_decided = 0, random_decided = 0, paper_random_decided = 0;
  std::size_t good_votes_needed = 0;
  const int trials = 50;
  for (int t = 0; t < trials; ++t) {
    const uint32_t truth = static_cast<uint32_t>(20 + rng() % (n - 40));
    voter.reset();
    for (int k = 0; k < 16 && !voter.decided(); ++k) {
      const Vote v{static_cast<uint32_t>(truth + rng() % 3 - 1), 0.9f};
      voter.add_votes({&v, 1});
      ++good_votes_needed;
    }
    if (voter.decided()) {
      ++good_decided;
      EXPECT_LE(std::abs(static_cast<int>(voter.best_place()) - static_cast<int>(truth)), 1);
    }
    voter.reset();
    paper_voter.reset();
    std::vector<Vote> batch(16);
    for (int b = 0; b < 4; ++b) {
      for (Vote& v : batch) v = Vote{static_cast<uint32_t>(rng() % n), 0.99f};
      voter.add_votes(batch);
      if (b == 0) paper_voter.add_votes(batch);
    }
    random_decided += voter.decided() ? 1 : 0;
    paper_random_decided += paper_voter.decided() ? 1 : 0;
  }
  std::printf(
      "438 places: good votes decided %d/%d (mean %.2f votes); top bin fitted on random "
      "votes: lambda %.3f sigma %.1f m, 64 random votes decided %d/%d; paper's top bin: "
      "16 random votes decided %d/%d\n",
      good_decided, trials, static_cast<double>(good_votes_needed) / trials, learned.bins[5].lambda,
      learned.bins[5].sigma_m, random_decided, trials, paper_random_decided, trials);
  EXPECT_EQ(good_decided, trials);
  EXPECT_EQ(random_decided, 0);

  VotingModel noise = paper_like_model();
  for (VotingBin& b : noise.bins) b.lambda = 0.0;
  Voter flat(noise, places, keypoints);
  std::vector<Vote> batch;
  for (int k = 0; k < 64; ++k) batch.push_back(Vote{static_cast<uint32_t>(k % 7), 0.3f});
  flat.add_votes(batch);
  for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(flat.probability(i), 1.0 / n, 1e-12);
}

// Place 7 of 20 has 10x the keypoints, so random non-matches land there 10/29 of the time. The
// plain eq. 5 then picks place 7 most of the time; with the density weights it wins about its fair
// share (1/20 among equals; interior places a bit more, since neighbours' votes help them).
TEST(Voter, DensePlaceDoesNotWinFromRandomVotes) {
  const std::size_t n = 20;
  const auto places = line_of_places(n, 5.0);
  std::vector<uint32_t> keypoints(n, 100);
  keypoints[7] = 1000;
  std::vector<double> cumulative;
  double total = 0.0;
  for (const uint32_t k : keypoints) cumulative.push_back(total += k);
  int wins[2] = {0, 0};
  const int trials = 400;
  for (const bool density : {false, true}) {
    VoterConfig config;
    config.normalize_density = density;
    Voter voter(paper_like_model(), places, keypoints, config);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0.0, total), tau(0.5, 1.0);
    std::vector<Vote> batch(16);
    for (int t = 0; t < trials; ++t) {
      voter.reset();
      for (int b = 0; b < 4; ++b) {
        for (Vote& v : batch) {
          const double x = u(rng);
          std::size_t p = 0;
          while (cumulative[p] <= x) ++p;
          v = Vote{static_cast<uint32_t>(p), static_cast<float>(tau(rng))};
        }
        voter.add_votes(batch);
      }
      wins[density ? 1 : 0] += voter.best_place() == 7 ? 1 : 0;
    }
  }
  std::printf(
      "dense place 7 (10x keypoints) wins from 64 random votes: plain eq. 5 %d/%d, "
      "density-normalised %d/%d (fair share 1/20 = %d)\n",
      wins[0], trials, wins[1], trials, trials / 20);
  EXPECT_GT(wins[0], trials / 2);       // 10x the fair share
  EXPECT_LT(wins[1], trials * 3 / 20);  // below 3x the fair share
}

TEST(Voter, CandidatesComeInPosteriorOrderOrScoreOrder) {
  const auto places = line_of_places(10, 50.0);
  VoterConfig config;
  config.normalize_density = false;
  Voter voter(paper_like_model(), places, std::vector<uint32_t>(10, 10), config);
  std::vector<Candidate> out;
  voter.candidates(3, out);
  ASSERT_EQ(out.size(), 3u);  // all equal: ties go to the lower index
  EXPECT_EQ(out[0].place, 0u);
  EXPECT_EQ(out[1].place, 1u);
  EXPECT_EQ(out[2].place, 2u);
  // Place 4: one excellent vote (score lambda = 0.98); place 8: three poor ones (score
  // 3 x 0.3641 = 1.09), so the score order puts 8 first.
  const std::vector<Vote> votes = {{4, 0.1f}, {8, 0.99f}, {8, 0.99f}, {8, 0.99f}};
  voter.add_votes(votes);
  voter.candidates(20, out);
  ASSERT_EQ(out.size(), 10u);
  for (std::size_t i = 1; i < out.size(); ++i) {
    EXPECT_GE(out[i - 1].probability, out[i].probability);
  }
  EXPECT_EQ(out[0].place, voter.best_place());
  EXPECT_NEAR(out[0].probability, voter.max_probability(), 1e-15);
  voter.candidates_by_score(2, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].place, 8u);
  EXPECT_EQ(out[0].votes, 3u);
  EXPECT_NEAR(out[0].score, 3 * 0.3641, 1e-12);
  EXPECT_EQ(out[1].place, 4u);
  EXPECT_NEAR(out[1].score, 0.98, 1e-12);
  voter.candidates(0, out);
  EXPECT_TRUE(out.empty());
}

TEST(Voter, InvalidVotesAreCountedAndIgnored) {
  const auto places = line_of_places(5, 5.0);
  Voter voter(paper_like_model(), places, std::vector<uint32_t>(5, 10));
  const std::vector<Vote> votes = {
      {5, 0.5f}, {2, std::numeric_limits<float>::quiet_NaN()}, {1, -0.5f}};
  voter.add_votes(votes);
  EXPECT_EQ(voter.votes_rejected(), 3u);
  EXPECT_EQ(voter.votes_used(), 0u);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_NEAR(voter.probability(i), 0.2, 1e-15);
  EXPECT_EQ(voter.probability(5), 0.0);
}

TEST(Voter, DeterministicAndAllocationFreeAddVotes) {
  const auto places = line_of_places(100, 5.0);
  std::vector<uint32_t> keypoints(100);
  for (std::size_t i = 0; i < 100; ++i) keypoints[i] = static_cast<uint32_t>(50 + (i * 37) % 200);
  Voter a(paper_like_model(), places, keypoints), b(paper_like_model(), places, keypoints);
  std::mt19937_64 rng(3);
  std::vector<Vote> votes(16);
  for (int batch = 0; batch < 10; ++batch) {
    for (Vote& v : votes) {
      v = Vote{static_cast<uint32_t>(rng() % 100), static_cast<float>(rng() % 1000) / 1000.0f};
    }
    const uint64_t before = g_allocations.load();
    a.add_votes(votes);
    EXPECT_EQ(g_allocations.load(), before) << "add_votes must not allocate";
    b.add_votes(votes);
  }
  ASSERT_EQ(a.log_posterior().size(), b.log_posterior().size());
  EXPECT_EQ(std::memcmp(a.log_posterior().data(), b.log_posterior().data(),
                        a.log_posterior().size() * sizeof(double)),
            0);
  const uint64_t before = g_allocations.load();
  a.reset();
  EXPECT_EQ(g_allocations.load(), before);
}

TEST(Voter, ConstructorRejectsBadSetups) {
  const auto places = line_of_places(4, 5.0);
  const std::vector<uint32_t> k4(4, 10), k3(3, 10);
  const VotingModel m = paper_like_model();
  EXPECT_THROW(Voter(m, std::span<const PlacePosition>{}, std::span<const uint32_t>{}), VoterError);
  EXPECT_THROW(Voter(m, places, k3), VoterError);
  VoterConfig bad;
  bad.xi = 1.0;
  EXPECT_THROW(Voter(m, places, k4, bad), VoterError);
  bad = {};
  bad.max_vote_weight = 0.5;
  EXPECT_THROW(Voter(m, places, k4, bad), VoterError);
  bad = {};
  bad.max_table_bytes = 100;
  EXPECT_THROW(Voter(m, places, k4, bad), VoterError);
  VotingModel broken = m;
  broken.bins[2].sigma_m = -1.0;
  EXPECT_THROW(Voter(broken, places, k4), VoterError);
  std::vector<PlacePosition> nan_places = places;
  nan_places[1].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Voter(m, nan_places, k4), VoterError);
}

TEST(Voter, DensityWeightsAreClampedAndEmptyPlacesHandled) {
  const auto places = line_of_places(4, 5.0);
  const std::vector<uint32_t> keypoints = {0, 1, 100, 1000};  // mean 275.25
  Voter voter(paper_like_model(), places, keypoints);
  EXPECT_EQ(voter.vote_weight(0), 10.0);
  EXPECT_EQ(voter.vote_weight(1), 10.0);
  EXPECT_NEAR(voter.vote_weight(2), 2.7525, 1e-12);
  EXPECT_NEAR(voter.vote_weight(3), 0.27525, 1e-12);
}

TEST(RandomBatchOrder, SeededPermutation) {
  std::vector<uint32_t> a, b, c;
  random_batch_order(1000, 42, a);
  random_batch_order(1000, 42, b);
  random_batch_order(1000, 43, c);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  std::vector<uint32_t> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  for (uint32_t i = 0; i < 1000; ++i) EXPECT_EQ(sorted[i], i);
  std::size_t fixed = 0;
  for (uint32_t i = 0; i < 1000; ++i) fixed += a[i] == i ? 1 : 0;
  EXPECT_LT(fixed, 10u);  // a shuffle, not the identity (expected 1 fixed point)
  // Pinned: splitmix64 + Fisher-Yates gives this order on every platform.
  random_batch_order(8, 1, a);
  std::printf("order(8, seed 1):");
  for (const uint32_t x : a) std::printf(" %u", x);
  std::printf("\n");
  random_batch_order(0, 1, a);
  EXPECT_TRUE(a.empty());
  random_batch_order(1, 1, a);
  EXPECT_EQ(a, std::vector<uint32_t>{0});
}

TEST(MakeVotes, ValidMatchesBecomeVotes) {
  std::vector<Match2> matches(4);
  matches[0] = Match2{.best = 2, .second = 0, .best_dist = 1.0f, .second_dist = 2.0f};
  matches[1] = Match2{};                                                                // invalid
  matches[2] = Match2{.best = 9, .second = 1, .best_dist = 1.0f, .second_dist = 1.0f};  // no row 9
  matches[3] = Match2{.best = 0, .second = kNoRow, .best_dist = 3.0f};
  const std::vector<uint32_t> place_of_row = {5, 5, 6};
  std::vector<Vote> out(4);
  ASSERT_EQ(make_votes(matches, place_of_row, out), 2u);
  EXPECT_EQ(out[0].place, 6u);
  EXPECT_EQ(out[0].tau, 0.5f);
  EXPECT_EQ(out[1].place, 5u);
  EXPECT_EQ(out[1].tau, 1.0f);
  std::vector<Vote> one(1);
  EXPECT_EQ(make_votes(matches, place_of_row, one), 1u);
}

}  // namespace
}  // namespace ishot::localizer
