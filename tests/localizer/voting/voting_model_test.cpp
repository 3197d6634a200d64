// The voting-precision model (paper eq. 6, Fig. 4): CDF, binning, and the least-squares CDF fit
// on samples of a known mixture, on an exact CDF, and on the paper's own Fig. 4 data.
#include "localizer/voting/voting_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace ishot::localizer {
namespace {

// Distances drawn from lambda * HN(sigma) + (1 - lambda) * U(0, d_max), Box-Muller on a fixed
// engine so the sample is the same on every run.
std::vector<double> sample_mixture(double lambda, double sigma, double d_max, std::size_t n,
                                   uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto u01 = [&rng] { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53; };
  std::vector<double> d(n);
  for (double& x : d) {
    if (u01() < lambda) {
      const double g = std::sqrt(-2.0 * std::log(u01())) * std::cos(2.0 * std::numbers::pi * u01());
      x = std::abs(g) * sigma;
    } else {
      x = u01() * d_max;
    }
  }
  return d;
}

std::vector<TrainingVote> votes_at(double tau, const std::vector<double>& distances) {
  std::vector<TrainingVote> out;
  for (std::size_t i = 0; i < distances.size(); ++i) {
    // A direction that varies, so the distance really is ||voted - truth|| in 3D.
    const double a = 0.37 * static_cast<double>(i);
    const Eigen::Vector3d dir(std::cos(a) * 0.8, std::sin(a) * 0.8, 0.6);
    TrainingVote v;
    v.tau = tau;
    v.truth_m = Eigen::Vector3d(100.0, -50.0, 3.0);
    v.voted_place_m = v.truth_m + distances[i] * dir;
    out.push_back(v);
  }
  return out;
}

TEST(VotingModel, CdfIsTheMixtureOfErfAndUniform) {
  EXPECT_EQ(mixture_cdf(0.6, 5.0, 400.0, 0.0), 0.0);
  EXPECT_EQ(mixture_cdf(0.6, 5.0, 400.0, -3.0), 0.0);
  // d = sigma: erf(1/sqrt 2) = 0.682689492...
  EXPECT_NEAR(mixture_cdf(0.6, 5.0, 400.0, 5.0), 0.6 * 0.6826894921370859 + 0.4 * 5.0 / 400.0,
              1e-15);
  EXPECT_NEAR(mixture_cdf(0.6, 5.0, 400.0, 400.0), 1.0, 1e-15);
  EXPECT_NEAR(mixture_cdf(0.6, 5.0, 400.0, 900.0), 1.0, 1e-15);

  VotingModel m;
  m.d_max_m = 400.0;
  m.bins = {VotingBin{.tau_max = 1.0, .lambda = 0.6, .sigma_m = 5.0}};
  // pdf integrates to the CDF (midpoint rule).
  double integral = 0.0;
  const double step = 0.01;
  for (double d = step / 2; d < 50.0; d += step) integral += m.pdf(0, d) * step;
  EXPECT_NEAR(integral, m.cdf(0, 50.0), 1e-6);
  EXPECT_NEAR(m.pdf(0, 0.0), 0.6 * std::sqrt(2.0 / std::numbers::pi) / 5.0 + 0.4 / 400.0, 1e-15);
  EXPECT_LT(m.pdf(0, 401.0), 1e-300);  // beyond d_max only the (underflowing) half-normal
}

TEST(VotingModel, BinsFollowThePaperEdges) {
  VotingModel m;
  for (const double e : kPaperTauEdges) m.bins.push_back(VotingBin{.tau_max = e});
  EXPECT_EQ(m.bin_of(0.0), 0);
  EXPECT_EQ(m.bin_of(0.4999), 0);
  EXPECT_EQ(m.bin_of(0.5), 1);
  EXPECT_EQ(m.bin_of(0.7069), 1);
  EXPECT_EQ(m.bin_of(0.707), 2);
  EXPECT_EQ(m.bin_of(0.9), 3);
  EXPECT_EQ(m.bin_of(0.95), 4);
  EXPECT_EQ(m.bin_of(0.975), 5);
  EXPECT_EQ(m.bin_of(1.0), 5);
  EXPECT_EQ(m.bin_of(1.5), 5);
  EXPECT_EQ(m.bin_of(-0.1), -1);
  EXPECT_EQ(m.bin_of(std::numeric_limits<double>::quiet_NaN()), -1);
}

TEST(VotingModel, FitOfAnExactCdfReturnsItsParameters) {
  std::vector<double> d, f;
  for (double x = 0.0; x <= 300.0; x += 2.5) {
    d.push_back(x);
    f.push_back(mixture_cdf(0.62, 5.5, 300.0, x));
  }
  const MixtureFit fit = fit_mixture_cdf(d, f, 300.0, FitConfig{});
  EXPECT_NEAR(fit.lambda, 0.62, 1e-6);
  EXPECT_NEAR(fit.sigma_m, 5.5, 1e-5);
  EXPECT_LT(fit.cdf_rms_error, 1e-7);
}

// Tolerance: lambda within 0.02 and sigma within 5 % from 20000 votes per bin (the standard
// error of lambda is about sqrt(lambda (1 - lambda) / n) = 0.003).
TEST(VotingModel, FitRecoversLambdaAndSigmaFromMixtureSamples) {
  const std::vector<double> good = sample_mixture(0.85, 6.0, 400.0, 20000, 1);
  const std::vector<double> poor = sample_mixture(0.35, 14.0, 400.0, 20000, 2);
  std::vector<TrainingVote> votes = votes_at(0.3, good);
  const std::vector<TrainingVote> more = votes_at(0.99, poor);
  votes.insert(votes.end(), more.begin(), more.end());
  FitConfig config;
  config.d_max_m = 400.0;
  const VotingModel model = fit_voting_model(votes, config);
  ASSERT_EQ(model.bins.size(), 6u);
  EXPECT_EQ(model.d_max_m, 400.0);
  EXPECT_EQ(model.bins[0].votes, 20000u);
  EXPECT_NEAR(model.bins[0].lambda, 0.85, 0.02);
  EXPECT_NEAR(model.bins[0].sigma_m, 6.0, 0.3);
  EXPECT_EQ(model.bins[5].votes, 20000u);
  EXPECT_NEAR(model.bins[5].lambda, 0.35, 0.02);
  EXPECT_NEAR(model.bins[5].sigma_m, 14.0, 0.7);
  for (std::size_t k = 1; k < 5; ++k) {
    EXPECT_EQ(model.bins[k].votes, 0u);
    EXPECT_EQ(model.bins[k].lambda, 0.0) << "an empty bin carries no evidence";
  }
  std::printf(
      "fit from 20000 samples: lambda %.4f sigma %.3f (true 0.85, 6); lambda %.4f sigma "
      "%.3f (true 0.35, 14); rms %.4f %.4f\n",
      model.bins[0].lambda, model.bins[0].sigma_m, model.bins[5].lambda, model.bins[5].sigma_m,
      model.bins[0].cdf_rms_error, model.bins[5].cdf_rms_error);

  // Same votes, same model, bit for bit.
  const VotingModel again = fit_voting_model(votes, config);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(std::memcmp(&again.bins[k].lambda, &model.bins[k].lambda, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&again.bins[k].sigma_m, &model.bins[k].sigma_m, sizeof(double)), 0);
  }
}

// Few votes in the tail (200 votes, lambda 0.95: about 10 uniform ones spread over 410 m): the
// CDF on the regular grid still pins lambda through the plateau level (within 0.03).
TEST(VotingModel, FewVotesStillGiveThePlateauLevel) {
  FitConfig config;
  config.d_max_m = 410.0;
  const VotingModel model =
      fit_voting_model(votes_at(0.1, sample_mixture(0.95, 5.0, 410.0, 200, 4)), config);
  std::printf("200 votes (true 0.95, 5 m): lambda %.4f sigma %.3f\n", model.bins[0].lambda,
              model.bins[0].sigma_m);
  EXPECT_NEAR(model.bins[0].lambda, 0.95, 0.03);
  EXPECT_NEAR(model.bins[0].sigma_m, 5.0, 1.0);
}

TEST(VotingModel, DMaxDefaultsToTheLargestTrainingDistance) {
  const std::vector<double> d = sample_mixture(0.5, 5.0, 250.0, 2000, 3);
  FitConfig config;
  const VotingModel model = fit_voting_model(votes_at(0.6, d), config);
  EXPECT_NEAR(model.d_max_m, *std::max_element(d.begin(), d.end()), 1e-9);
  EXPECT_NEAR(model.bins[1].lambda, 0.5, 0.05);
}

TEST(VotingModel, TooFewVotesGiveAnUninformativeBin) {
  FitConfig config;
  config.d_max_m = 100.0;
  config.min_votes_per_bin = 10;
  const VotingModel model = fit_voting_model(votes_at(0.2, {1.0, 2.0, 3.0}), config);
  EXPECT_EQ(model.bins[0].votes, 3u);
  EXPECT_EQ(model.bins[0].lambda, 0.0);
}

TEST(VotingModel, BadInputsThrow) {
  FitConfig config;
  config.tau_edges = {0.5, 0.4, 1.0};
  EXPECT_THROW((void)fit_voting_model(std::vector<TrainingVote>{}, config), VotingModelError);
  config.tau_edges = {0.5, 0.9};
  EXPECT_THROW((void)fit_voting_model(std::vector<TrainingVote>{}, config), VotingModelError);
  config.tau_edges = {1.0};
  // No distance > 0 and no d_max given.
  EXPECT_THROW((void)fit_voting_model(std::vector<TrainingVote>{}, config), VotingModelError);
  EXPECT_THROW((void)fit_voting_model(std::vector<std::vector<double>>(2), config),
               VotingModelError);
  const std::vector<double> x{1.0, 2.0}, y{0.5};
  EXPECT_THROW((void)fit_mixture_cdf(x, y, 10.0, FitConfig{}), VotingModelError);

  VotingModel m;
  m.bins = {VotingBin{.tau_max = 1.0, .lambda = 1.5}};
  EXPECT_THROW(m.validate(), VotingModelError);
  m.bins = {VotingBin{.tau_max = 1.0, .sigma_m = 0.0}};
  EXPECT_THROW(m.validate(), VotingModelError);
  m.bins = {VotingBin{.tau_max = 0.9}};
  EXPECT_THROW(m.validate(), VotingModelError);
  m.bins = {VotingBin{.tau_max = 1.0}};
  m.d_max_m = -1.0;
  EXPECT_THROW(m.validate(), VotingModelError);
  m.d_max_m = 10.0;
  m.descriptor = "ISHOT C";
  EXPECT_THROW(m.validate(), VotingModelError);
  m.descriptor = "ishot-c";
  EXPECT_NO_THROW(m.validate());
}

// The paper's Fig. 4 (lower), from its LaTeX source (2Plots.tex), every 5 m from 0 to 410 m: the
// empirical CDF of the votes with 0.866 < tau < 0.922 and 0.975 < tau < 1, and the paper's fitted
// curve of each (d_max = 410 m: the fitted curves reach 1 there).
constexpr double kPaperCdfTau0866[83] = {0,
                                         0.391160563507268,
                                         0.666454140172779,
                                         0.767835791599883,
                                         0.792046890308263,
                                         0.808621659283972,
                                         0.818000134333097,
                                         0.829839255030033,
                                         0.837011030067599,
                                         0.841722920913536,
                                         0.846575465217561,
                                         0.850048974495015,
                                         0.853975550199963,
                                         0.85740509100555,
                                         0.859940143390499,
                                         0.86316554486242,
                                         0.869310433439854,
                                         0.87207506327293,
                                         0.873587251497905,
                                         0.87843979580193,
                                         0.882908805676427,
                                         0.886965567313839,
                                         0.891401908987499,
                                         0.893537347203392,
                                         0.89543033391879,
                                         0.89780694552968,
                                         0.90112450132937,
                                         0.901638119762814,
                                         0.903963731124542,
                                         0.905618288215482,
                                         0.907857409898469,
                                         0.909968581770999,
                                         0.912385834323934,
                                         0.91448609574751,
                                         0.916671045131715,
                                         0.918526755567615,
                                         0.922207364643498,
                                         0.924814287070288,
                                         0.927384409349891,
                                         0.927845573134812,
                                         0.928882640019564,
                                         0.930204267939766,
                                         0.932712913529038,
                                         0.933188235851216,
                                         0.934693423204779,
                                         0.937609301844866,
                                         0.938656388699519,
                                         0.94120036732526,
                                         0.944498690917416,
                                         0.948128425014047,
                                         0.949281334476351,
                                         0.951481811419631,
                                         0.953361120485352,
                                         0.955036999188288,
                                         0.956638577850208,
                                         0.958562367603875,
                                         0.960532794684903,
                                         0.961685704147207,
                                         0.964361592775764,
                                         0.965074576259031,
                                         0.968003589487586,
                                         0.970523903195878,
                                         0.970523903195878,
                                         0.974790576009129,
                                         0.976497245134429,
                                         0.977371224888111,
                                         0.981385057830946,
                                         0.984938286993457,
                                         0.985888931637812,
                                         0.986961936483917,
                                         0.988102710057144,
                                         0.990652674514945,
                                         0.991656132750654,
                                         0.991656132750654,
                                         0.993120639364932,
                                         0.997832530210869,
                                         0.997832530210869,
                                         0.997832530210869,
                                         0.997832530210869,
                                         0.997832530210869,
                                         1,
                                         1,
                                         1};
constexpr double kPaperFitTau0866[83] = {0,
                                         0.381279773850502,
                                         0.650947969971226,
                                         0.786229751718887,
                                         0.835021247559831,
                                         0.848569041088226,
                                         0.852534093448397,
                                         0.854720483862945,
                                         0.856678872176544,
                                         0.858616945071151,
                                         0.860553755050542,
                                         0.862490510135043,
                                         0.864427263549056,
                                         0.866364016927456,
                                         0.868300770305325,
                                         0.870237523683188,
                                         0.872174277061051,
                                         0.874111030438913,
                                         0.876047783816776,
                                         0.877984537194639,
                                         0.879921290572502,
                                         0.881858043950365,
                                         0.883794797328228,
                                         0.885731550706091,
                                         0.887668304083954,
                                         0.889605057461816,
                                         0.891541810839679,
                                         0.893478564217542,
                                         0.895415317595405,
                                         0.897352070973268,
                                         0.899288824351131,
                                         0.901225577728994,
                                         0.903162331106857,
                                         0.905099084484719,
                                         0.907035837862582,
                                         0.908972591240445,
                                         0.910909344618308,
                                         0.912846097996171,
                                         0.914782851374034,
                                         0.916719604751897,
                                         0.91865635812976,
                                         0.920593111507622,
                                         0.922529864885485,
                                         0.924466618263348,
                                         0.926403371641211,
                                         0.928340125019074,
                                         0.930276878396937,
                                         0.9322136317748,
                                         0.934150385152662,
                                         0.936087138530525,
                                         0.938023891908388,
                                         0.939960645286251,
                                         0.941897398664114,
                                         0.943834152041977,
                                         0.94577090541984,
                                         0.947707658797703,
                                         0.949644412175565,
                                         0.951581165553428,
                                         0.953517918931291,
                                         0.955454672309154,
                                         0.957391425687017,
                                         0.95932817906488,
                                         0.961264932442743,
                                         0.963201685820606,
                                         0.965138439198468,
                                         0.967075192576331,
                                         0.969011945954194,
                                         0.970948699332057,
                                         0.97288545270992,
                                         0.974822206087783,
                                         0.976758959465646,
                                         0.978695712843508,
                                         0.980632466221371,
                                         0.982569219599234,
                                         0.984505972977097,
                                         0.98644272635496,
                                         0.988379479732823,
                                         0.990316233110686,
                                         0.992252986488549,
                                         0.994189739866411,
                                         0.996126493244274,
                                         0.998063246622137,
                                         1};
constexpr double kPaperCdfTau0975[83] = {0,
                                         0.146774526541186,
                                         0.241445685422991,
                                         0.300731889692081,
                                         0.331145852638636,
                                         0.351967064246866,
                                         0.368002631249136,
                                         0.389167049642117,
                                         0.403181326686117,
                                         0.418225638585319,
                                         0.43295706413477,
                                         0.445174638993642,
                                         0.456026273806181,
                                         0.467873786497086,
                                         0.474242848077651,
                                         0.484372214988706,
                                         0.492793164965071,
                                         0.500780894300646,
                                         0.509012536099249,
                                         0.520696080500537,
                                         0.528415284645539,
                                         0.535513424966526,
                                         0.546659282732515,
                                         0.553868597665073,
                                         0.562934602215683,
                                         0.57144327042097,
                                         0.579604646046448,
                                         0.588798846761165,
                                         0.597855283305847,
                                         0.606818613170958,
                                         0.614413126940965,
                                         0.621816773301409,
                                         0.629155104244258,
                                         0.635223301723997,
                                         0.642908550425546,
                                         0.650251647643807,
                                         0.657572313118543,
                                         0.663420195046575,
                                         0.670146414971702,
                                         0.674346438426227,
                                         0.680208870108338,
                                         0.686434724892694,
                                         0.693840417589887,
                                         0.699960687702461,
                                         0.706578540751017,
                                         0.711767683692358,
                                         0.718180013354312,
                                         0.725050862797079,
                                         0.729194214270957,
                                         0.736359408549093,
                                         0.742152544348437,
                                         0.747681019121414,
                                         0.753582985506584,
                                         0.760600443820222,
                                         0.767139124805565,
                                         0.774187725685684,
                                         0.780994660249913,
                                         0.787692973517904,
                                         0.796516777582645,
                                         0.80233849793363,
                                         0.809697346111175,
                                         0.819986898359428,
                                         0.829781048811556,
                                         0.836480787555876,
                                         0.846932379997015,
                                         0.8598326188889,
                                         0.868026151234731,
                                         0.879185060356418,
                                         0.888440102965677,
                                         0.896190573014056,
                                         0.904430546433912,
                                         0.911237480998141,
                                         0.920061285062882,
                                         0.926067403796025,
                                         0.934346107995763,
                                         0.942238206041246,
                                         0.950215082483702,
                                         0.959939274718315,
                                         0.966127397049432,
                                         0.970892251244392,
                                         0.97974126617789,
                                         0.982982663589427,
                                         1};
constexpr double kPaperFitTau0975[83] = {0,
                                         0.116549247419029,
                                         0.21837259854671,
                                         0.296453779829357,
                                         0.349668112288632,
                                         0.382830292554616,
                                         0.402862802235734,
                                         0.415747301966848,
                                         0.425355134536672,
                                         0.433688715004441,
                                         0.441599872517154,
                                         0.449391265364866,
                                         0.45715355086874,
                                         0.464909762001554,
                                         0.47266488327005,
                                         0.48041983625822,
                                         0.488174766869116,
                                         0.49592969491584,
                                         0.503684622709254,
                                         0.511439550481086,
                                         0.519194478251333,
                                         0.526949406021478,
                                         0.534704333791618,
                                         0.542459261561758,
                                         0.550214189331897,
                                         0.557969117102037,
                                         0.565724044872177,
                                         0.573478972642317,
                                         0.581233900412456,
                                         0.588988828182596,
                                         0.596743755952736,
                                         0.604498683722875,
                                         0.612253611493015,
                                         0.620008539263155,
                                         0.627763467033294,
                                         0.635518394803434,
                                         0.643273322573574,
                                         0.651028250343713,
                                         0.658783178113853,
                                         0.666538105883993,
                                         0.674293033654133,
                                         0.682047961424272,
                                         0.689802889194412,
                                         0.697557816964552,
                                         0.705312744734691,
                                         0.713067672504831,
                                         0.720822600274971,
                                         0.728577528045111,
                                         0.73633245581525,
                                         0.74408738358539,
                                         0.75184231135553,
                                         0.759597239125669,
                                         0.767352166895809,
                                         0.775107094665949,
                                         0.782862022436088,
                                         0.790616950206228,
                                         0.798371877976368,
                                         0.806126805746507,
                                         0.813881733516647,
                                         0.821636661286787,
                                         0.829391589056927,
                                         0.837146516827066,
                                         0.844901444597206,
                                         0.852656372367346,
                                         0.860411300137485,
                                         0.868166227907625,
                                         0.875921155677765,
                                         0.883676083447904,
                                         0.891431011218044,
                                         0.899185938988184,
                                         0.906940866758324,
                                         0.914695794528463,
                                         0.922450722298603,
                                         0.930205650068743,
                                         0.937960577838882,
                                         0.945715505609022,
                                         0.953470433379162,
                                         0.961225361149301,
                                         0.968980288919441,
                                         0.976735216689581,
                                         0.984490144459721,
                                         0.99224507222986,
                                         1};

// Our least-squares CDF fit on the paper's empirical points reproduces the paper's fitted curves:
// max |F_ours - F_paper| < 1e-3 over 0..410 m. lambda, sigma of the paper's curves (solved from
// two of their points: 0.8412 / 8.34 m and 0.3641 / 13.03 m) are met within 0.005 and 0.1 m.
void check_paper_bin(const double (&empirical)[83], const double (&paper_fit)[83],
                     double paper_lambda, double paper_sigma_m, const char* name) {
  std::vector<double> d, f;
  for (int k = 0; k < 83; ++k) {
    d.push_back(5.0 * k);
    f.push_back(empirical[k]);
  }
  const MixtureFit fit = fit_mixture_cdf(d, f, 410.0, FitConfig{});
  double worst = 0.0;
  for (int k = 0; k < 83; ++k) {
    worst =
        std::max(worst, std::abs(mixture_cdf(fit.lambda, fit.sigma_m, 410.0, d[k]) - paper_fit[k]));
  }
  std::printf(
      "paper Fig. 4 %s: lambda %.4f sigma %.3f m, rms vs empirical %.4f, max |ours - "
      "paper's curve| %.2e\n",
      name, fit.lambda, fit.sigma_m, fit.cdf_rms_error, worst);
  EXPECT_LT(worst, 1e-3) << name;
  EXPECT_NEAR(fit.lambda, paper_lambda, 0.005) << name;
  EXPECT_NEAR(fit.sigma_m, paper_sigma_m, 0.1) << name;
}

TEST(VotingModel, FitOnThePapersFig4DataMatchesThePapersCurves) {
  check_paper_bin(kPaperCdfTau0866, kPaperFitTau0866, 0.8412, 8.34, "0.866-0.922");
  check_paper_bin(kPaperCdfTau0975, kPaperFitTau0975, 0.3641, 13.03, "0.975-1");
}

}  // namespace
}  // namespace ishot::localizer
