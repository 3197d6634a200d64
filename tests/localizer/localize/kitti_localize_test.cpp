// Localization on real data: a map from KITTI odometry 00 frames 0, 94 and 198 (one
// place per frame, world = cam0 of frame 0, LiDAR pose = P_i * Tr) localizes the queries 3, 5, 95
// and 199 to the right place with the pose within 0.5 m of the ground truth. Also: the database
// survives a file round trip (mmap) unchanged in behaviour, the same seed gives the same pose bit
// for bit with 1 and 2 workers, and a second localize() allocates little.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/localize/fit_level.hpp"
#include "localizer/localize/localizer.hpp"
#include "localizer/localize/map_builder.hpp"
#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"
#include "tests/support/counting_allocator.hpp"
#include "tests/support/kitti_scans.hpp"
#include "tests/support/shared_data.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using namespace ishot::localizer;
using ishot::platform::ThreadFactory;
using ishot::platform::WorkerPool;
using ishot::test::read_kitti_bin;

Eigen::Isometry3d parse_3x4(const std::string& text) {
  std::istringstream f(text);
  double m[12];
  for (double& v : m) f >> v;
  Eigen::Matrix3d R;
  R << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(m[3], m[7], m[11]);
  return T;
}

// frame -> T_world_velo = P_frame * Tr (PROVENANCE.md: poses.txt line k is frame_ids.txt[k]).
std::map<int, Eigen::Isometry3d> lidar_poses(const fs::path& dir) {
  std::ifstream ids(dir / "frame_ids.txt"), poses(dir / "poses.txt"), calib(dir / "calib.txt");
  std::string line;
  std::getline(calib, line);
  const Eigen::Isometry3d Tr = parse_3x4(line.substr(3));
  std::map<int, Eigen::Isometry3d> out;
  std::string id;
  while (std::getline(ids, id) && std::getline(poses, line))
    out[std::stoi(id)] = parse_3x4(line) * Tr;
  return out;
}

class KittiLocalize : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path dir = ishot::test::shared_data_root() / "real-scans/kitti00-start";
    if (!fs::exists(dir / "velodyne/000199.bin")) return;
    poses_ = new std::map<int, Eigen::Isometry3d>(lidar_poses(dir));
    pool_ = new WorkerPool(ThreadFactory{}, {2, "kitti-test", -1});
    MapBuildConfig config;
    config.features = ishot::test::kitti_feature_config();
    config.intensity = IntensityChannel::kRaw;
    MapBuilder builder(config);
    for (const int frame : {0, 94, 198}) {
      char name[32];
      std::snprintf(name, sizeof name, "velodyne/%06d.bin", frame);
      const Cloud velo = read_kitti_bin(dir / name);
      const Eigen::Isometry3f T = poses_->at(frame).cast<float>();
      Place place;
      place.id = static_cast<uint32_t>(frame);
      place.T_world_base = poses_->at(frame);
      place.cloud.reserve(velo.size());
      for (std::size_t i = 0; i < velo.size(); ++i) {
        const Eigen::Vector3f p = T * velo.point(i);
        place.cloud.push_back(p.x(), p.y(), p.z(), velo.intensity[i]);
      }
      builder.add_place(place, T.translation(), *pool_);
    }
    db_copy_ = new PlaceDb(builder.db());
    db_path_ = new fs::path(ishot::test::temp_dir() / "kitti.ishotdb");
    write_place_db(builder.db(), *db_path_);
    db_ = new MappedPlaceDb(*db_path_);
  }
  static void TearDownTestSuite() {
    delete db_;
    delete db_copy_;
    delete db_path_;
    delete pool_;
    delete poses_;
  }
  void SetUp() override {
    ISHOT_SHARED_FILE(query, "real-scans/kitti00-start/velodyne/000199.bin");
    ASSERT_NE(db_, nullptr);
  }
  static Cloud query(int frame) {
    char name[64];
    std::snprintf(name, sizeof name, "real-scans/kitti00-start/velodyne/%06d.bin", frame);
    return read_kitti_bin(ishot::test::shared_data_root() / name);
  }

  // Query 95 localized with 6 keypoints (ISS-BR non-max suppression over 12 m instead of 0.8),
  // the plain counting voter and `config`.
  static LocalizeResult localize_keypoint_poor(const LocalizerConfig& config) {
    const DbFeatures f = feature_config_from_db(db_->view());
    FeatureConfig sparse = f.features;
    sparse.iss.non_max_radius_m = 12.0f;
    CountingVoter voter(keypoints_per_place(db_->view()), {});
    Localizer localizer(db_->view(), sparse, f.intensity, config, voter, pool_->size());
    return localizer.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  }

  static std::map<int, Eigen::Isometry3d>* poses_;
  static WorkerPool* pool_;
  static fs::path* db_path_;
  static MappedPlaceDb* db_;
  static PlaceDb* db_copy_;  // the built database in memory, for variants of its metadata
};
std::map<int, Eigen::Isometry3d>* KittiLocalize::poses_ = nullptr;
WorkerPool* KittiLocalize::pool_ = nullptr;
fs::path* KittiLocalize::db_path_ = nullptr;
MappedPlaceDb* KittiLocalize::db_ = nullptr;
PlaceDb* KittiLocalize::db_copy_ = nullptr;

TEST_F(KittiLocalize, DatabaseHoldsThreePlacesWithTheMapsFeatureConfig) {
  const PlaceDbView& view = db_->view();
  ASSERT_EQ(view.place_count(), 3u);
  EXPECT_EQ(view.place_id[1], 94u);
  for (std::size_t p = 0; p < 3; ++p) {
    EXPECT_GT(view.keypoint_count(p), 50u) << p;
    EXPECT_GT(view.voxel_count(p), 8000u) << p;  // ~9,300-11,200 (docs/icp.md)
  }
  const DbFeatures f = feature_config_from_db(view);
  EXPECT_EQ(f.intensity, IntensityChannel::kRaw);
  EXPECT_EQ(f.features.ishot.intensity_scale, 1.0f);
  EXPECT_EQ(f.features.shot.radius_m, 7.0f);
  ASSERT_NE(view.find_descriptors("ishot"), nullptr);
  ASSERT_NE(view.find_descriptors("shot"), nullptr);
}

// The bound is 0.5 m from the ground truth. Frames 0-5 are the exception the data
// imposes: their scans and the KITTI ground truth disagree by 0.11-0.17 m per frame along the
// driving direction (docs/icp.md, "Frames 0-1"), which adds up to ~0.44 m for 0-3 and ~0.67 m
// for 0-5. So every query must also land where a plain ICP from the ground-truth pose lands
// (the scans' own optimum, 5 cm), and the ground-truth bound is 0.5 m plus that known drift.
TEST_F(KittiLocalize, QueriesLocalizeToTheirPlaceWithinHalfAMetre) {
  const DbFeatures f = feature_config_from_db(db_->view());
  struct Expected {
    int frame;
    uint32_t place;
    double max_gt_error_m;
  };
  const std::array<Expected, 4> expected{
      {{3, 0, 0.5 + 0.05}, {5, 0, 0.5 + 0.3}, {95, 94, 0.1}, {199, 198, 0.1}}};
  CountingVoter voter(keypoints_per_place(db_->view()), {});
  Localizer localizer(db_->view(), f.features, f.intensity, LocalizerConfig{}, voter,
                      pool_->size());
  for (const Expected& e : expected) {
    const int frame = e.frame;
    const Cloud scan = query(frame);
    const LocalizeResult r = localizer.localize(scan, {}, Eigen::Vector3f::Zero(), *pool_);
    const Eigen::Isometry3d& truth = poses_->at(frame);
    const double error_m = (r.T_map_base.translation() - truth.translation()).norm();
    const double rotation_deg =
        Eigen::AngleAxisd(r.T_map_base.linear().transpose() * truth.linear()).angle() * 180.0 /
        3.14159265358979;
    std::printf(
        "frame %3d: %s place %u p=%.3f err %.3f m %.3f deg, fitness %.3f m2, residual %.4f m2, "
        "inliers %.2f, %d/%d kp, %d cand; ms prepare %.0f describe %.0f match %.0f verify %.0f "
        "icp %.0f total %.0f\n",
        frame, to_string(r.status), r.place_id, r.probability, error_m, rotation_deg,
        r.icp_fitness_m2, r.icp_residual_m2, r.icp_inlier_ratio, r.described, r.keypoints,
        r.candidates_tried, r.time_ms.prepare, r.time_ms.describe, r.time_ms.match,
        r.time_ms.verify, r.time_ms.icp, r.time_ms.total);
    EXPECT_TRUE(r.success) << frame << ": " << to_string(r.status);
    EXPECT_EQ(r.place_id, e.place) << frame;
    EXPECT_LT(error_m, e.max_gt_error_m) << frame;
    EXPECT_LT(rotation_deg, 1.0) << frame;

    // Reference: ICP alone from the ground truth against the same place voxels.
    PreparedCloud prepared;
    prepare_cloud(scan, Eigen::Vector3f::Zero(), f.features, *pool_, prepared);
    const PlaceDbView& v = db_->view();
    std::size_t p = 0;
    while (v.place_id[p] != e.place) ++p;
    Cloud target;
    Normals normals;
    for (uint64_t i = v.voxel_first(p); i < v.voxel_first(p) + v.voxel_count(p); ++i) {
      target.push_back(v.voxel_x[i], v.voxel_y[i], v.voxel_z[i], v.voxel_intensity[i]);
      normals.nx.push_back(v.voxel_nx[i]);
      normals.ny.push_back(v.voxel_ny[i]);
      normals.nz.push_back(v.voxel_nz[i]);
      normals.curvature.push_back(0.0f);
      normals.valid.push_back(v.voxel_nx[i] != 0.0f || v.voxel_ny[i] != 0.0f ||
                              v.voxel_nz[i] != 0.0f);
    }
    const NeighborSearch search(target);
    PointToPlaneIcp icp;
    const IcpResult reference = icp.align(prepared.voxels, target, normals, search, truth, *pool_);
    EXPECT_LT((reference.T_target_source.translation() - r.T_map_base.translation()).norm(), 0.05)
        << frame << ": not the scans' own optimum";
  }
}

// The slack gate (LocalizerConfig::max_slack) reads the residual in units of the map's stored
// fit level: the map of these three frames has none, so it does not test; with a stored level
// that puts query 199's accepted pose at half the gate the pose is the same bit for bit, and
// at twice the gate that place is refused as degenerate.
TEST_F(KittiLocalize, SlackGateMeasuresTheResidualInTheMapsFitLevel) {
  const DbFeatures f = feature_config_from_db(db_->view());
  CountingVoter voter(keypoints_per_place(db_->view()), {});
  const LocalizerConfig config;
  ASSERT_GT(config.max_slack, 0.0);
  Localizer plain(db_->view(), f.features, f.intensity, config, voter, pool_->size());
  const LocalizeResult base = plain.localize(query(199), {}, Eigen::Vector3f::Zero(), *pool_);
  ASSERT_TRUE(base.success) << to_string(base.status);
  ASSERT_EQ(base.place_id, 198u);
  EXPECT_EQ(base.refused.degenerate, 0);
  // The level at which this pose's slack equals the gate.
  const double level_at_gate =
      base.icp_residual_m2 / (config.max_slack * base.icp_weakest_constraint);
  for (const double share : {0.5, 2.0}) {
    SCOPED_TRACE(share);
    PlaceDb with_level = *db_copy_;
    with_level.metadata.emplace_back(kFitResidualKey, std::to_string(level_at_gate / share));
    Localizer gated(with_level.view(), f.features, f.intensity, config, voter, pool_->size());
    const LocalizeResult r = gated.localize(query(199), {}, Eigen::Vector3f::Zero(), *pool_);
    if (share < 1.0) {
      ASSERT_TRUE(r.success);
      EXPECT_EQ(r.refused.degenerate, 0);
      EXPECT_TRUE(r.T_map_base.isApprox(base.T_map_base, 0.0));
    } else {
      EXPECT_GE(r.refused.degenerate, 1);
      EXPECT_TRUE(!r.success || r.place_id != 198u || !r.T_map_base.isApprox(base.T_map_base, 0.0));
    }
  }
}

// The loose free-space gate (LocalizerConfig::max_loose_free_space) weighs the share of the
// place the scan looked through by the residual in units of the map's stored fit level: with a
// stored level that puts an accepted pose at half the gate the pose is the same bit for bit, at
// twice the gate that place is refused for free space. (The slack gate is off here: the level
// moves it too.)
TEST_F(KittiLocalize, LooseFreeSpaceGateWeighsTheShareByTheResidualInTheMapsFitLevel) {
  const DbFeatures f = feature_config_from_db(db_->view());
  CountingVoter voter(keypoints_per_place(db_->view()), {});
  LocalizerConfig config;
  config.max_slack = 0.0;
  ASSERT_GT(config.max_loose_free_space, 0.0);
  Localizer plain(db_->view(), f.features, f.intensity, config, voter, pool_->size());
  // The query whose accepted pose looks through the most of its place (a share of 0 cannot be
  // weighed).
  int frame = -1;
  LocalizeResult base;
  for (const int q : {3, 5, 95, 199}) {
    const LocalizeResult r = plain.localize(query(q), {}, Eigen::Vector3f::Zero(), *pool_);
    ASSERT_TRUE(r.success) << q << ": " << to_string(r.status);
    if (frame < 0 || r.free_space_violation > base.free_space_violation) {
      frame = q;
      base = r;
    }
  }
  ASSERT_GT(base.free_space_violation, 0.0);
  EXPECT_EQ(base.refused.free_space, 0);
  const double level_at_gate =
      base.free_space_violation * base.icp_residual_m2 / config.max_loose_free_space;
  for (const double share : {0.5, 2.0}) {
    SCOPED_TRACE(share);
    PlaceDb with_level = *db_copy_;
    with_level.metadata.emplace_back(kFitResidualKey, std::to_string(level_at_gate / share));
    Localizer gated(with_level.view(), f.features, f.intensity, config, voter, pool_->size());
    const LocalizeResult r = gated.localize(query(frame), {}, Eigen::Vector3f::Zero(), *pool_);
    if (share < 1.0) {
      ASSERT_TRUE(r.success) << frame;
      EXPECT_EQ(r.refused.free_space, 0);
      EXPECT_TRUE(r.T_map_base.isApprox(base.T_map_base, 0.0));
    } else {
      EXPECT_GE(r.refused.free_space, 1);
      EXPECT_TRUE(!r.success || r.place_id != base.place_id ||
                  !r.T_map_base.isApprox(base.T_map_base, 0.0));
    }
  }
}

TEST_F(KittiLocalize, SameSeedSamePoseBitForBitWithOneAndTwoWorkersAndFewAllocations) {
  const DbFeatures f = feature_config_from_db(db_->view());
  CountingVoter voter(keypoints_per_place(db_->view()), {});
  LocalizerConfig config;
  config.max_keypoints = 64;  // fewer keypoints: the test stays fast
  Localizer localizer(db_->view(), f.features, f.intensity, config, voter, 2);
  const Cloud scan = query(95);
  WorkerPool one(ThreadFactory{}, {1, "kitti-one", -1});
  const LocalizeResult a = localizer.localize(scan, {}, Eigen::Vector3f::Zero(), *pool_);
  const uint64_t before = g_allocations.load();
  const LocalizeResult b = localizer.localize(scan, {}, Eigen::Vector3f::Zero(), *pool_);
  const uint64_t allocations = g_allocations.load() - before;
  const LocalizeResult c = localizer.localize(scan, {}, Eigen::Vector3f::Zero(), one);
  std::printf("second localize(): %llu allocations (%d keypoints, %d described)\n",
              static_cast<unsigned long long>(allocations), b.keypoints, b.described);
  ASSERT_TRUE(a.success);
  for (const LocalizeResult* r : {&b, &c}) {
    EXPECT_EQ(r->success, a.success);
    EXPECT_EQ(r->place_id, a.place_id);
    EXPECT_EQ(std::memcmp(r->T_map_base.matrix().data(), a.T_map_base.matrix().data(),
                          sizeof(double) * 16),
              0);
    EXPECT_EQ(r->icp_residual_m2, a.icp_residual_m2);
  }
  // A different seed picks other keypoints (and still finds the place).
  config.seed = 2;
  Localizer other(db_->view(), f.features, f.intensity, config, voter, 2);
  const LocalizeResult d = other.localize(scan, {}, Eigen::Vector3f::Zero(), *pool_);
  EXPECT_EQ(d.place_id, a.place_id);
  // Allocations of a repeated call: the neighbour index of the prepared scan and per-call
  // descriptor buffers only, not per keypoint (bound measured, docs/localization.md).
  EXPECT_LT(allocations, 400u);
}

// A voter that is decided on the wrong place after the first batch (as the probabilistic voter
// can be with few keypoints); once verification rejects that place it defers to vote counting.
class WrongFirstVoter final : public PlaceVoter {
 public:
  WrongFirstVoter(std::span<const uint64_t> keypoints, uint32_t wrong)
      : counting_(keypoints, {}), wrong_(wrong) {}
  void reset() override {
    counting_.reset();
    batches_ = 0;
    rejected_.clear();
  }
  void add_votes(std::span<const PlaceVote> votes) override {
    counting_.add_votes(votes);
    ++batches_;
  }
  bool decided() const override { return batches_ > 0 && !wrong_rejected(); }
  void reject(uint32_t place) override {
    rejected_.push_back(place);
    counting_.reject(place);
  }
  void candidates(std::size_t max_candidates, std::vector<PlaceScore>& out) const override {
    if (decided()) {
      out.assign(1, PlaceScore{wrong_, 0.9});
      return;
    }
    counting_.candidates(max_candidates, out);
  }
  bool wrong_rejected() const {
    return std::find(rejected_.begin(), rejected_.end(), wrong_) != rejected_.end();
  }
  std::vector<uint32_t> rejected_;

 private:
  CountingVoter counting_;
  uint32_t wrong_;
  int batches_ = 0;
};

// After a decision whose place fails verification, voting resumes on the remaining keypoints
// and the right place is found: query 95 is first sent to place index 2 (frame 198, 400 m away).
TEST_F(KittiLocalize, VotingResumesAfterTheDecidedPlaceFailsVerification) {
  const DbFeatures f = feature_config_from_db(db_->view());
  WrongFirstVoter voter(keypoints_per_place(db_->view()), 2);
  Localizer localizer(db_->view(), f.features, f.intensity, LocalizerConfig{}, voter,
                      pool_->size());
  const LocalizeResult r = localizer.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  EXPECT_TRUE(r.decided);
  ASSERT_EQ(voter.rejected_, std::vector<uint32_t>{2u});
  EXPECT_TRUE(r.success) << to_string(r.status);
  EXPECT_EQ(r.place_id, 94u);
  // 198 (wrong), 94 (accepted), then 0 as the one rival the uniqueness test finds farther
  // than 10 m: it does not fit.
  EXPECT_EQ(r.candidates_tried, 3);
  EXPECT_GT(r.batches, 1);              // voted on after the rejection
  EXPECT_EQ(r.described, r.keypoints);  // the counting voter never decides: every keypoint
  EXPECT_LT((r.T_map_base.translation() - poses_->at(95).translation()).norm(), 0.1);

  // Only one verification allowed and no rest of the map: the wrong place is the last word.
  // Its correlative search (every failing scan gets one) finds nothing acceptable 400 m from
  // the scan either.
  LocalizerConfig one;
  one.max_candidates = 1;
  one.dense_fallback.rest_of_map = false;
  for (const bool search : {false, true}) {
    one.search_every_scan = search;
    Localizer single(db_->view(), f.features, f.intensity, one, voter, pool_->size());
    const LocalizeResult s = single.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
    EXPECT_FALSE(s.success) << search;
    EXPECT_EQ(s.status, LocalizeStatus::kNotVerified);
    EXPECT_EQ(s.candidates_tried, search ? 2 : 1);
    EXPECT_FALSE(s.searched);
    EXPECT_EQ(s.place_id, 198u);
    EXPECT_EQ(s.batches, 1);
  }
  // With the rest of the map the places not verified follow, in the voter's order: 94 is
  // verified there and accepted at its true pose, then 0 is tried as its rival.
  one.dense_fallback.rest_of_map = true;
  Localizer rest(db_->view(), f.features, f.intensity, one, voter, pool_->size());
  const LocalizeResult t = rest.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  ASSERT_TRUE(t.success) << to_string(t.status);
  EXPECT_EQ(t.place_id, 94u);
  EXPECT_FALSE(t.searched);
  EXPECT_FALSE(t.dense_fallback);
  EXPECT_EQ(t.candidates_tried, 4);  // 198, its search, 94, the rival 0
  EXPECT_LT((t.T_map_base.translation() - poses_->at(95).translation()).norm(), 0.1);
}

// The probe before each verification's ICP: the wrong place the voter sends first is refused by
// the probe, without a full ICP, and the accepted pose is the same bit for bit as without it
// (the full ICP starts from the grouping's transform either way).
TEST_F(KittiLocalize, ProbeFirstRefusesTheWrongPlaceCheaplyAndKeepsThePoseBits) {
  const DbFeatures f = feature_config_from_db(db_->view());
  WrongFirstVoter voter(keypoints_per_place(db_->view()), 2);
  LocalizerConfig full_icp;
  full_icp.probe_first = false;
  Localizer probing(db_->view(), f.features, f.intensity, LocalizerConfig{}, voter, pool_->size());
  Localizer plain(db_->view(), f.features, f.intensity, full_icp, voter, pool_->size());
  const LocalizeResult p = probing.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  const LocalizeResult q = plain.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  ASSERT_TRUE(p.success) << to_string(p.status);
  ASSERT_TRUE(q.success) << to_string(q.status);
  EXPECT_EQ(p.place_id, 94u);
  EXPECT_EQ(q.place_id, 94u);
  EXPECT_EQ(p.candidates_tried, q.candidates_tried);
  // 198 first, then 94 accepted, then one rival (always probed first): the wrong place's full
  // ICP is the one saved.
  EXPECT_EQ(p.refused.probe, 2);
  EXPECT_EQ(p.refused.icp, 0);
  EXPECT_EQ(q.refused.probe, 1);
  EXPECT_EQ(q.refused.icp, 1);
  EXPECT_EQ(
      std::memcmp(p.T_map_base.matrix().data(), q.T_map_base.matrix().data(), sizeof(double) * 16),
      0);
}

// A scan with 6 keypoints (ISS-BR non-max suppression over 12 m instead of 0.8) cannot give the
// 8 consistent correspondences a cluster needs, in any place. The dense fallback verifies the
// same places again with SHOT at one scan voxel per metre and finds the pose; without it the scan
// stays unverified. KITTI's true poses fit at ~0.006 m^2 (HDL-64 noise; the simulated VLP-16's at
// ~0.001), so the residual gate here is 0.01 (docs/localization.md).
// A voter sure of its ranking after one batch: the given places, best first (their matches'
// NNDR cannot tell identical places apart, so vote counting would not rank them at all).
class FixedVoter final : public PlaceVoter {
 public:
  explicit FixedVoter(std::vector<PlaceScore> ranking) : initial_(std::move(ranking)) {}
  void reset() override {
    ranking_ = initial_;
    voted_ = false;
  }
  void add_votes(std::span<const PlaceVote>) override { voted_ = true; }
  bool decided() const override { return voted_; }
  void reject(uint32_t place) override {
    std::erase_if(ranking_, [place](const PlaceScore& s) { return s.place == place; });
  }
  void candidates(std::size_t max_candidates, std::vector<PlaceScore>& out) const override {
    out.assign(ranking_.begin(), ranking_.begin() + static_cast<std::ptrdiff_t>(
                                                        std::min(max_candidates, ranking_.size())));
  }

 private:
  std::vector<PlaceScore> initial_, ranking_;
  bool voted_ = false;
};

// A look-alike place: frame 94's cloud once where it was scanned and once 200 m away (a site
// that repeats a design). Query 95 fits both, so it is refused as ambiguous, also when the
// fallback finds its pose; without the uniqueness test it is localized at the place the voter
// ranks first.
TEST_F(KittiLocalize, AScanThatFitsTwoPlacesIsAmbiguous) {
  MapBuildConfig config;
  config.features = ishot::test::kitti_feature_config();
  config.intensity = IntensityChannel::kRaw;
  MapBuilder builder(config);
  const Cloud velo = query(94);
  Eigen::Isometry3d shift = Eigen::Isometry3d::Identity();
  shift.translation() = Eigen::Vector3d(200.0, 0.0, 0.0);
  for (const auto& [id, T_world] :
       {std::pair{94u, poses_->at(94)}, std::pair{1000u, shift * poses_->at(94)}}) {
    Place place;
    place.id = id;
    place.T_world_base = T_world;
    const Eigen::Isometry3f T = T_world.cast<float>();
    for (std::size_t i = 0; i < velo.size(); ++i) {
      const Eigen::Vector3f p = T * velo.point(i);
      place.cloud.push_back(p.x(), p.y(), p.z(), velo.intensity[i]);
    }
    builder.add_place(place, T.translation(), *pool_);
  }
  const PlaceDb twins = builder.take();
  const PlaceDbView view = twins.view();  // the localizer keeps a reference to it
  const DbFeatures f = feature_config_from_db(view);
  FixedVoter voter({{0, 0.6}, {1, 0.4}});  // place indices: 94, then its copy
  Localizer localizer(view, f.features, f.intensity, LocalizerConfig{}, voter, pool_->size());
  const LocalizeResult r = localizer.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.status, LocalizeStatus::kAmbiguous) << to_string(r.status);
  EXPECT_TRUE(r.T_map_base.isApprox(Eigen::Isometry3d::Identity()));  // no pose given out
  EXPECT_EQ(r.candidates_tried, 2);

  LocalizerConfig trusting;
  trusting.uniqueness.competitors = 0;
  Localizer first(view, f.features, f.intensity, trusting, voter, pool_->size());
  const LocalizeResult t = first.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  ASSERT_TRUE(t.success) << to_string(t.status);
  EXPECT_EQ(t.place_id, 94u);
  EXPECT_LT((t.T_map_base.translation() - poses_->at(95).translation()).norm(), 0.1);
  EXPECT_EQ(t.candidates_tried, 1);

  // The fallback's poses get the same test. Query 95 with 6 keypoints has no cluster in either
  // place; the dense fallback, or the correlative search, accepts it at 94 and then at the copy.
  FeatureConfig sparse = f.features;
  sparse.iss.non_max_radius_m = 12.0f;
  for (const bool dense : {true, false}) {
    SCOPED_TRACE(dense ? "dense fallback" : "search");
    LocalizerConfig c;
    c.dense_fallback.accept_residual_m2 = 0.01;  // KITTI's fits (the dense fallback's test)
    if (!dense) c.dense_fallback.below_keypoints = 0;
    for (const int competitors : {3, 0}) {
      c.uniqueness.competitors = competitors;
      Localizer fallback(view, sparse, f.intensity, c, voter, pool_->size());
      const LocalizeResult d = fallback.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
      EXPECT_LT(d.keypoints, 8);
      EXPECT_EQ(d.dense_fallback, dense);
      EXPECT_EQ(d.searched, !dense);
      if (competitors > 0) {
        EXPECT_FALSE(d.success);
        EXPECT_EQ(d.status, LocalizeStatus::kAmbiguous) << to_string(d.status);
        EXPECT_TRUE(d.T_map_base.isApprox(Eigen::Isometry3d::Identity()));
      } else {
        ASSERT_TRUE(d.success) << to_string(d.status);
        EXPECT_EQ(d.place_id, 94u);
        EXPECT_LT((d.T_map_base.translation() - poses_->at(95).translation()).norm(), 0.1);
      }
    }
  }
}

// The time budget: a budget that has run out when the scan is prepared stops before any
// verification with no pose; an ample one changes nothing, bit for bit, against no budget.
TEST_F(KittiLocalize, TimeBudgetBoundsTheWorkAndAnAmpleOneChangesNothing) {
  const DbFeatures f = feature_config_from_db(db_->view());
  CountingVoter voter(keypoints_per_place(db_->view()), {});
  LocalizerConfig tiny;
  tiny.time_budget_ms = 1e-3;  // 1 us: spent by the preparation alone
  Localizer bounded(db_->view(), f.features, f.intensity, tiny, voter, pool_->size());
  const LocalizeResult t = bounded.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  EXPECT_FALSE(t.success);
  EXPECT_TRUE(t.budget_exhausted);
  EXPECT_EQ(t.status, LocalizeStatus::kBudgetExhausted) << to_string(t.status);
  EXPECT_EQ(t.candidates_tried, 0);  // bounded work: nothing verified ...
  EXPECT_EQ(t.batches, 0);           // ... nothing voted
  EXPECT_TRUE(t.T_map_base.isApprox(Eigen::Isometry3d::Identity()));

  LocalizerConfig ample;
  ample.time_budget_ms = 1e6;
  Localizer unbounded(db_->view(), f.features, f.intensity, LocalizerConfig{}, voter,
                      pool_->size());
  Localizer generous(db_->view(), f.features, f.intensity, ample, voter, pool_->size());
  for (const int frame : {95, 199}) {
    const LocalizeResult a = unbounded.localize(query(frame), {}, Eigen::Vector3f::Zero(), *pool_);
    const LocalizeResult b = generous.localize(query(frame), {}, Eigen::Vector3f::Zero(), *pool_);
    ASSERT_TRUE(a.success) << frame;
    ASSERT_TRUE(b.success) << frame;
    EXPECT_FALSE(b.budget_exhausted);
    EXPECT_EQ(a.place_id, b.place_id);
    EXPECT_EQ(a.candidates_tried, b.candidates_tried);
    EXPECT_EQ(std::memcmp(a.T_map_base.matrix().data(), b.T_map_base.matrix().data(),
                          sizeof(double) * 16),
              0)
        << frame;
  }

  // Voting's share of the budget: a voter that never decides stops after one batch when that
  // share is spent, and the places go to verification by vote score.
  LocalizerConfig voting_cut;
  voting_cut.time_budget_ms = 1e6;
  voting_cut.vote_budget_share = 1e-12;
  Localizer cut(db_->view(), f.features, f.intensity, voting_cut, voter, pool_->size());
  const LocalizeResult c = cut.localize(query(95), {}, Eigen::Vector3f::Zero(), *pool_);
  EXPECT_EQ(c.batches, 1);
  EXPECT_EQ(c.described, 16);  // one batch of the default size, of 243 keypoints
  EXPECT_GT(c.keypoints, 100);
  EXPECT_FALSE(c.budget_exhausted);
  ASSERT_TRUE(c.success) << to_string(c.status);  // 16 votes rank the true place first here
  EXPECT_EQ(c.place_id, 94u);

  LocalizerConfig negative;
  negative.time_budget_ms = -1.0;
  EXPECT_THROW(Localizer(db_->view(), f.features, f.intensity, negative, voter, pool_->size()),
               std::invalid_argument);
}

TEST_F(KittiLocalize, DenseFallbackLocalizesAScanWithTooFewKeypointsForACluster) {
  LocalizerConfig config;
  config.dense_fallback.accept_residual_m2 = 0.01;
  const LocalizeResult r = localize_keypoint_poor(config);
  EXPECT_LT(r.keypoints, 8);
  EXPECT_TRUE(r.success) << to_string(r.status);
  EXPECT_TRUE(r.dense_fallback);
  EXPECT_FALSE(r.searched);  // the dense correspondences found it
  EXPECT_EQ(r.place_id, 94u);
  EXPECT_LE(r.icp_residual_m2, config.dense_fallback.accept_residual_m2);
  EXPECT_LT((r.T_map_base.translation() - poses_->at(95).translation()).norm(), 0.1);

  config.dense_fallback.below_keypoints = 0;
  config.search_every_scan = false;
  const LocalizeResult s = localize_keypoint_poor(config);
  EXPECT_FALSE(s.success);
  EXPECT_EQ(s.status, LocalizeStatus::kNotVerified);
  EXPECT_FALSE(s.dense_fallback);
  EXPECT_GT(r.candidates_tried, s.candidates_tried);  // the same places, then again dense

  // Not keypoint-poor by the threshold, but searched as any failing scan: the search finds it.
  config.search_every_scan = true;
  const LocalizeResult t = localize_keypoint_poor(config);
  EXPECT_TRUE(t.success) << to_string(t.status);
  EXPECT_TRUE(t.searched);
  EXPECT_FALSE(t.dense_fallback);
  EXPECT_LE(t.icp_residual_m2, config.search_accept_residual_m2);
  EXPECT_LT((t.T_map_base.translation() - poses_->at(95).translation()).norm(), 0.1);

  const DbFeatures f = feature_config_from_db(db_->view());
  CountingVoter voter(keypoints_per_place(db_->view()), {});
  for (auto edit : {+[](DenseFallbackConfig& d) { d.spacing_m = 0.0f; },
                    +[](DenseFallbackConfig& d) { d.search_places = -1; },
                    +[](DenseFallbackConfig& d) { d.probe_points = 0; },
                    +[](DenseFallbackConfig& d) { d.probe_residual_m2 = 0.0; },
                    +[](DenseFallbackConfig& d) { d.search.cell_m = -0.5f; },
                    +[](DenseFallbackConfig& d) { d.probe.max_iterations = 0; }}) {
    LocalizerConfig bad;
    edit(bad.dense_fallback);
    EXPECT_THROW(Localizer(db_->view(), f.features, f.intensity, bad, voter, pool_->size()),
                 std::invalid_argument);
  }
}

// The same keypoint-poor scan when the dense correspondences fail too (one dense descriptor per
// 1 km cell: no cluster anywhere): the correlative search around the places' centres gives ICP
// its start, and the pose is found without any descriptor correspondence. Without the search
// (search_places = 0) the scan stays unverified.
TEST_F(KittiLocalize, CorrelativeSearchLocalizesAScanWithoutConsistentCorrespondences) {
  LocalizerConfig config;
  config.dense_fallback.accept_residual_m2 = 0.01;  // KITTI's fits, as above
  config.dense_fallback.spacing_m = 1000.0f;
  const LocalizeResult r = localize_keypoint_poor(config);
  EXPECT_LT(r.keypoints, 8);
  EXPECT_TRUE(r.success) << to_string(r.status);
  EXPECT_TRUE(r.dense_fallback);
  EXPECT_TRUE(r.searched);
  EXPECT_EQ(r.grouping_inliers, 0);
  EXPECT_LE(r.icp_residual_m2, config.dense_fallback.accept_residual_m2);
  EXPECT_LT((r.T_map_base.translation() - poses_->at(95).translation()).norm(), 0.1);
  EXPECT_LT(Eigen::AngleAxisd(r.T_map_base.linear().transpose() * poses_->at(95).linear()).angle(),
            0.01);

  config.dense_fallback.search_places = 0;
  const LocalizeResult s = localize_keypoint_poor(config);
  EXPECT_FALSE(s.success);
  EXPECT_FALSE(s.searched);
  EXPECT_EQ(s.status, LocalizeStatus::kNotVerified);
}

// Synthetic stress from real scans: queries 95 and 199 turned about the sensor's vertical by
// 0-180 deg and cropped to an azimuth sector of 60-100 % of the scan (what a vehicle that faces
// another way and sees part of the place would scan). Every one must localize to its place
// within 0.5 m, and none may be accepted elsewhere.
TEST_F(KittiLocalize, RotatedAndCroppedQueriesLocalizeAndNoneIsWrong) {
  const DbFeatures f = feature_config_from_db(db_->view());
  CountingVoter voter(keypoints_per_place(db_->view()), {});
  Localizer localizer(db_->view(), f.features, f.intensity, LocalizerConfig{}, voter,
                      pool_->size());
  int tried = 0, ok = 0, wrong = 0;
  for (const int frame : {95, 199}) {
    const Cloud scan = query(frame);
    for (const double yaw_deg : {0.0, 60.0, 120.0, 180.0}) {
      for (const double keep : {1.0, 0.8, 0.6}) {
        const Eigen::Matrix3f R =
            Eigen::AngleAxisf(static_cast<float>(yaw_deg * M_PI / 180.0), Eigen::Vector3f::UnitZ())
                .toRotationMatrix();
        Cloud q;
        for (std::size_t i = 0; i < scan.size(); ++i) {
          const Eigen::Vector3f p = scan.point(i);
          const double azimuth_deg = std::atan2(p.y(), p.x()) * 180.0 / M_PI + 180.0;
          if (azimuth_deg > 360.0 * keep) continue;
          const Eigen::Vector3f r = R * p;
          q.push_back(r.x(), r.y(), r.z(), scan.intensity[i]);
        }
        // The turned scan's frame is the sensor's turned by -yaw: T_world_query = T * R^-1.
        Eigen::Isometry3d truth = poses_->at(frame);
        truth.linear() = truth.linear() * R.transpose().cast<double>();
        const LocalizeResult r = localizer.localize(q, {}, Eigen::Vector3f::Zero(), *pool_);
        const double error_m = (r.T_map_base.translation() - truth.translation()).norm();
        ++tried;
        ok += r.success && error_m < 0.5 ? 1 : 0;
        wrong += r.success && error_m >= 0.5 ? 1 : 0;
        EXPECT_TRUE(r.success && error_m < 0.5)
            << frame << " yaw " << yaw_deg << " keep " << keep << ": " << to_string(r.status)
            << " err " << error_m << " m, residual " << r.icp_residual_m2 << ", free-space "
            << r.free_space_violation;
      }
    }
  }
  EXPECT_EQ(wrong, 0);
  std::printf("rotated/cropped KITTI queries: %d of %d localized, %d wrong\n", ok, tried, wrong);
}

}  // namespace
