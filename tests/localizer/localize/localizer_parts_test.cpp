// The parts that localize() composes, each on its own: the scan's time budget, the voting loop,
// the verification of one place and the fallback search, on the three-place KITTI 00 map
// (places 0, 94, 198; queries 95 and 199 a metre or two from places 94 and 198).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/localize/fallback_search.hpp"
#include "localizer/localize/keypoint_voting.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/localize/place_verifier.hpp"
#include "localizer/localize/scan_budget.hpp"
#include "platform/clock.hpp"
#include "platform/worker_pool.hpp"
#include "tests/support/kitti_map.hpp"

namespace {

using namespace ishot::localizer;
using ishot::platform::ThreadFactory;
using ishot::platform::WorkerPool;

TEST(ScanBudget, UnboundedNeverExpires) {
  ScanBudget b;
  b.start(ishot::platform::monotonic_ns(), 0.0, 0.5);
  b.begin_steps();
  bool exhausted = false;
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(b.expired(exhausted));
  EXPECT_FALSE(exhausted);
  EXPECT_FALSE(b.voting_over());
}

TEST(ScanBudget, ASpentBudgetStaysSpentAndVotingEndsAtItsShare) {
  ScanBudget b;
  b.start(ishot::platform::monotonic_ns(), 200.0, 0.5);  // 200 ms, voting 100 ms
  b.begin_steps();
  bool exhausted = false;
  EXPECT_FALSE(b.expired(exhausted));  // a step of ~0 ms fits
  EXPECT_FALSE(b.voting_over());
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  EXPECT_TRUE(b.voting_over());
  // The last step took 120 ms: another as long would end past the deadline at 200 ms.
  EXPECT_TRUE(b.expired(exhausted));
  EXPECT_TRUE(exhausted);
  b.start(ishot::platform::monotonic_ns(), 200.0, 0.5);  // a new scan; the flag is the caller's
  EXPECT_TRUE(b.expired(exhausted));
  exhausted = false;
  b.begin_steps();
  EXPECT_FALSE(b.expired(exhausted));
}

class LocalizerParts : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!std::filesystem::exists(ishot::test::kitti00_dir() / "velodyne/000199.bin")) return;
    pool_ = new WorkerPool(ThreadFactory{}, {2, "parts-test", -1});
    poses_ = new std::map<int, Eigen::Isometry3d>(ishot::test::kitti00_poses());
    db_ = new PlaceDb(ishot::test::kitti00_map(*poses_, *pool_));
    view_ = new PlaceDbView(db_->view());  // the parts keep a reference to the view itself
  }
  static void TearDownTestSuite() {
    delete view_;
    delete db_;
    delete poses_;
    delete pool_;
  }
  void SetUp() override {
    ISHOT_SHARED_FILE(query, "real-scans/kitti00-start/velodyne/000199.bin");
    ASSERT_NE(db_, nullptr);
    features_ = feature_config_from_db(*view_);
  }
  // The query prepared as localize() prepares it (sensor frame, viewpoint at the origin).
  void prepare(int frame, PreparedCloud& out) const {
    prepare_cloud(ishot::test::kitti00_frame(frame), {}, Eigen::Vector3f::Zero(),
                  features_.features, *pool_, out);
  }
  static uint32_t index_of(uint32_t place_id) {
    const PlaceDbView& v = *view_;
    for (uint32_t p = 0; p < v.place_count(); ++p) {
      if (v.place_id[p] == place_id) return p;
    }
    return UINT32_MAX;
  }
  double error_m(const LocalizeResult& r, int frame) const {
    return (r.T_map_base.translation() - poses_->at(frame).translation()).norm();
  }
  const DescriptorSectionView& shot() const { return *view_->find_descriptors(kVerifySection); }

  static WorkerPool* pool_;
  static std::map<int, Eigen::Isometry3d>* poses_;
  static PlaceDb* db_;
  static PlaceDbView* view_;
  DbFeatures features_;
};
WorkerPool* LocalizerParts::pool_ = nullptr;
std::map<int, Eigen::Isometry3d>* LocalizerParts::poses_ = nullptr;
PlaceDb* LocalizerParts::db_ = nullptr;
PlaceDbView* LocalizerParts::view_ = nullptr;

TEST_F(LocalizerParts, VotingDescribesBatchesUntilTheKeypointsAreUsed) {
  PreparedCloud scan;
  prepare(199, scan);
  const std::size_t n = scan.keypoints.size();
  ASSERT_GT(n, 40u);
  KeypointVoting voting(*view_, features_.features, features_.intensity, {}, pool_->size());
  // Plain vote counting never decides early: every keypoint up to `use` is voted, 16 a batch.
  CountingVoter voter(keypoints_per_place(*view_), {});
  voter.reset();
  ScanBudget unbounded;
  voting.start_scan(scan, 7);
  LocalizeResult r;
  std::size_t next = 0;
  const std::size_t use = 40;
  EXPECT_FALSE(voting.vote(next, use, voter, unbounded, *pool_, r));
  EXPECT_EQ(next, use);
  EXPECT_EQ(r.batches, 3);  // 16 + 16 + 8
  EXPECT_GT(r.described, 0);
  EXPECT_LE(r.described, 40);
  std::vector<PlaceScore> ranked;
  voter.candidates(3, ranked);
  ASSERT_FALSE(ranked.empty());
  EXPECT_EQ(view_->place_id[ranked.front().place], 198u);  // 199's own place leads

  // The same seed gives the same keypoints, so the same ranking; fit-model's vote_all one vote
  // per ok descriptor of every keypoint, each for a place of the map.
  CountingVoter again(keypoints_per_place(*view_), {});
  again.reset();
  KeypointVoting second(*view_, features_.features, features_.intensity, {}, pool_->size());
  second.start_scan(scan, 7);
  LocalizeResult r2;
  std::size_t next2 = 0;
  (void)second.vote(next2, use, again, unbounded, *pool_, r2);
  std::vector<PlaceScore> ranked2;
  again.candidates(3, ranked2);
  ASSERT_EQ(ranked2.size(), ranked.size());
  for (std::size_t i = 0; i < ranked.size(); ++i) {
    EXPECT_EQ(ranked2[i].place, ranked[i].place);
    EXPECT_EQ(ranked2[i].probability, ranked[i].probability);
  }
  std::vector<PlaceVote> all;
  voting.vote_all(scan, *pool_, all);
  EXPECT_GT(all.size(), static_cast<std::size_t>(r.described));
  EXPECT_LE(all.size(), n);
  for (const PlaceVote& v : all) EXPECT_LT(v.place, view_->place_count());
}

TEST_F(LocalizerParts, VerifierAcceptsTheRightPlaceAndRefusesAFarOne) {
  PreparedCloud scan;
  prepare(199, scan);
  const LocalizerConfig config;
  PlaceVerifier verifier(*view_, shot(), features_.features, config);
  verifier.set_scan(scan, Eigen::Vector3f::Zero());
  LocalizeResult far;
  EXPECT_FALSE(verifier.verify({index_of(0), 0.5}, config, *pool_, far, true));
  EXPECT_FALSE(far.success);
  EXPECT_EQ(far.candidates_tried, 1);
  const auto& f = far.refused;
  EXPECT_EQ(f.no_start + f.probe + f.icp + f.residual + f.degenerate + f.free_space, 1)
      << "one start refused at one gate";

  LocalizeResult near;
  ASSERT_TRUE(verifier.verify({index_of(198), 0.9}, config, *pool_, near, true));
  EXPECT_TRUE(near.success);
  EXPECT_EQ(near.status, LocalizeStatus::kLocalized);
  EXPECT_EQ(near.place_id, 198u);
  EXPECT_EQ(near.probability, 0.9);
  EXPECT_LT(error_m(near, 199), 0.5);
  EXPECT_LE(near.icp_residual_m2, config.icp.accept_residual_m2);
  ASSERT_EQ(verifier.tried().size(), 2u);  // in the order verified
  EXPECT_EQ(verifier.tried()[0].place, index_of(0));
  EXPECT_EQ(verifier.tried()[1].place, index_of(198));
  verifier.set_scan(scan, Eigen::Vector3f::Zero());
  EXPECT_TRUE(verifier.tried().empty());
}

TEST_F(LocalizerParts, FallbackSearchFindsThePoseTheVerificationRefused) {
  PreparedCloud scan;
  prepare(199, scan);
  LocalizerConfig config;
  config.icp.accept_residual_m2 = 1e-9;  // no ICP passes the normal verification's gate
  PlaceVerifier verifier(*view_, shot(), features_.features, config);
  verifier.set_scan(scan, Eigen::Vector3f::Zero());
  LocalizeResult r;
  ASSERT_FALSE(verifier.verify({index_of(198), 0.9}, config, *pool_, r, false));
  EXPECT_EQ(r.refused.residual, 1);

  FallbackSearch fallback(*view_, features_.features, config);
  ScanBudget unbounded;
  config.search_every_scan = false;  // enough keypoints, no search: nothing to do
  fallback.run(scan, {}, config, verifier, unbounded, *pool_, r);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.candidates_tried, 1);

  config.search_every_scan = true;  // the search's own gate (0.03 m^2) accepts the true fit
  fallback.run(scan, {}, config, verifier, unbounded, *pool_, r);
  ASSERT_TRUE(r.success) << to_string(r.status);
  EXPECT_TRUE(r.searched);
  EXPECT_FALSE(r.dense_fallback);
  EXPECT_EQ(r.place_id, 198u);
  EXPECT_LE(r.icp_residual_m2, fallback.search_accept_residual_m2());
  EXPECT_LT(error_m(r, 199), 0.5);
  EXPECT_EQ(r.candidates_tried, 2);  // the verification and one searched place
}

// The scan's place was not among those verified: the rest of the map reaches it, verified with
// the normal gates; without rest_of_map the fallback ends with the verified places.
TEST_F(LocalizerParts, FallbackGoesOnToThePlacesNotVerified) {
  PreparedCloud scan;
  prepare(199, scan);
  LocalizerConfig config;
  config.search_every_scan = false;
  PlaceVerifier verifier(*view_, shot(), features_.features, config);
  verifier.set_scan(scan, Eigen::Vector3f::Zero());
  LocalizeResult r;
  ASSERT_FALSE(verifier.verify({index_of(0), 0.9}, config, *pool_, r, false));  // far away
  FallbackSearch fallback(*view_, features_.features, config);
  ScanBudget unbounded;
  const std::vector<PlaceScore> unverified = {{index_of(94), 0.05}, {index_of(198), 0.01}};

  LocalizeResult without = r;
  config.dense_fallback.rest_of_map = false;
  fallback.run(scan, unverified, config, verifier, unbounded, *pool_, without);
  EXPECT_FALSE(without.success);
  EXPECT_EQ(without.candidates_tried, 1);

  config.dense_fallback.rest_of_map = true;
  fallback.run(scan, unverified, config, verifier, unbounded, *pool_, r);
  ASSERT_TRUE(r.success) << to_string(r.status);
  EXPECT_EQ(r.place_id, 198u);
  EXPECT_FALSE(r.searched);
  EXPECT_FALSE(r.dense_fallback);
  EXPECT_LE(r.icp_residual_m2, config.icp.accept_residual_m2);
  EXPECT_LT(error_m(r, 199), 0.5);
  EXPECT_EQ(r.candidates_tried, 3);  // place 0, then 94 and 198 of the rest
}

}  // namespace
