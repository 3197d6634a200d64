#include "localizer/localize/localizer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "localizer/features/shot.hpp"
#include "localizer/localize/fallback_search.hpp"
#include "localizer/localize/keypoint_voting.hpp"
#include "localizer/localize/map_builder.hpp"
#include "localizer/localize/place_verifier.hpp"
#include "localizer/localize/scan_budget.hpp"
#include "localizer/localize/uniqueness.hpp"
#include "platform/clock.hpp"

namespace ishot::localizer {

namespace {

using platform::ms_since;

// The feature settings a scan is prepared with: the map's, cut at the localizer's range.
FeatureConfig scan_features(const FeatureConfig& map, const LocalizerConfig& config) {
  FeatureConfig f = map;
  f.max_range_m = config.max_range_m;
  return f;
}

}  // namespace

const char* to_string(LocalizeStatus status) noexcept {
  switch (status) {
    case LocalizeStatus::kLocalized:
      return "localized";
    case LocalizeStatus::kNoKeypoints:
      return "no keypoints";
    case LocalizeStatus::kNoCandidate:
      return "no candidate";
    case LocalizeStatus::kNotVerified:
      return "not verified";
    case LocalizeStatus::kAmbiguous:
      return "ambiguous";
    case LocalizeStatus::kBudgetExhausted:
      return "budget exhausted";
  }
  return "?";
}

std::vector<uint64_t> keypoints_per_place(const PlaceDbView& db) {
  std::vector<uint64_t> out(db.place_count());
  for (std::size_t p = 0; p < out.size(); ++p) out[p] = db.keypoint_count(p);
  return out;
}

void load_icp_target(const PlaceDbView& db, std::size_t place, Cloud& target, Normals& normals) {
  const uint64_t first = db.voxel_first(place), count = db.voxel_count(place);
  target.resize(count);
  normals.resize(count);
  for (uint64_t i = 0; i < count; ++i) {
    const uint64_t v = first + i;
    target.x[i] = db.voxel_x[v];
    target.y[i] = db.voxel_y[v];
    target.z[i] = db.voxel_z[v];
    target.intensity[i] = db.voxel_intensity[v];
    normals.nx[i] = db.voxel_nx[v];
    normals.ny[i] = db.voxel_ny[v];
    normals.nz[i] = db.voxel_nz[v];
    normals.curvature[i] = 0.0f;
    const bool valid = db.voxel_nx[v] != 0.0f || db.voxel_ny[v] != 0.0f || db.voxel_nz[v] != 0.0f;
    normals.valid[i] = valid ? 1 : 0;
  }
}

// The parts of one localize(), composed below: the scan prepared once, the voting loop, the
// verification of one place, the fallback; the uniqueness test here.
struct Localizer::State {
  // A copy of the view (its spans and its table of descriptor sections): the caller's view may
  // be a temporary. Everything below that points into a view points into this one.
  const PlaceDbView db;
  FeatureConfig features;  // the map's, with the localizer's range cut
  IntensityChannel intensity;
  PlaceVoter& voter;
  KeypointVoting voting;
  PlaceVerifier verifier;
  FallbackSearch fallback;
  ScanBudget budget;
  // Scratch, kept across calls.
  PreparedCloud prepared;
  std::vector<PlaceScore> candidates;
  std::vector<PlaceScore> top;         // LocalizeResult::top_places
  std::vector<PlaceScore> rivals;      // has_rival's candidates
  std::vector<PlaceScore> unverified;  // list_unverified's
  std::vector<uint8_t> listed;         // per place: verified or in `unverified`

  State(const PlaceDbView& d, const FeatureConfig& f, IntensityChannel i, const LocalizerConfig& c,
        PlaceVoter& v, int workers)
      : db(d),
        features(f),
        intensity(i),
        voter(v),
        voting(db, f, i, {c.batch_size, c.matcher}, workers),
        verifier(db, shot_section(db), f, c),
        fallback(db, f, c) {}

  // The verification section of db; throws PlaceDbError without it.
  static const DescriptorSectionView& shot_section(const PlaceDbView& db) {
    const DescriptorSectionView* shot = db.find_descriptors(kVerifySection);
    if (shot == nullptr) {
      throw PlaceDbError("place database lacks the \"shot\" section", "section table");
    }
    return *shot;
  }

  void prepare(const Cloud& scan, std::span<const float> calibrated,
               const Eigen::Vector3f& viewpoint, platform::WorkerPool& pool) {
    if (intensity == IntensityChannel::kCalibrated && calibrated.size() != scan.size()) {
      throw std::invalid_argument(
          "Localizer: the map uses ISHOT-C; give calibrated intensity for every scan point "
          "(an intensity LUT)");
    }
    prepare_cloud(
        scan, intensity == IntensityChannel::kCalibrated ? calibrated : std::span<const float>(),
        viewpoint, features, pool, prepared);
    verifier.set_scan(prepared, viewpoint);
  }

  // UniquenessConfig: whether one of the voter's next best untried places accepts the scan at
  // a pose distinct from r's accepted one (rival_fits_elsewhere).
  bool has_rival(const PlaceScore& accepted, const LocalizerConfig& config,
                 platform::WorkerPool& pool, LocalizeResult& r) {
    const UniquenessConfig& u = config.uniqueness;
    if (u.competitors <= 0) return false;
    // Rivals mostly fail; a probe ICP tells them apart before the full one, whatever
    // LocalizerConfig::probe_first says.
    // Near places are skipped, so look further down the ranking than `competitors`.
    voter.candidates(4 * static_cast<std::size_t>(u.competitors) + 1, rivals);
    const Eigen::Vector3d at = r.T_map_base.translation();
    int checked = 0;
    for (const PlaceScore& rival : rivals) {
      if (checked == u.competitors) break;
      if (budget.expired(r.budget_exhausted))
        return true;  // unchecked: no pose, not an unproven one
      if (rival.place == accepted.place || !may_rival(db, rival.place, at, u)) continue;
      ++checked;
      if (rival_fits_elsewhere(r, u, [&](LocalizeResult& trial) {
            return verifier.verify(rival, config, pool, trial, /*probe_first=*/true);
          })) {
        return true;
      }
    }
    return false;
  }

  // The places not verified yet, for the fallback's rest of the map: in the voter's order (its
  // candidates: not rejected, probability > 0), then the others by index.
  void list_unverified() {
    unverified.clear();
    listed.assign(db.place_count(), 0);
    for (const PlaceScore& p : verifier.tried()) listed[p.place] = 1;
    voter.candidates(db.place_count(), rivals);  // has_rival's scratch, unused until a pose
    for (const PlaceScore& p : rivals) {
      if (listed[p.place] != 0) continue;
      listed[p.place] = 1;
      unverified.push_back(p);
    }
    for (std::size_t p = 0; p < listed.size(); ++p) {
      if (listed[p] == 0) unverified.push_back({static_cast<uint32_t>(p), 0.0});
    }
  }

  // The vote's first answer into r: the best place and the top places.
  void note_first_candidates(LocalizeResult& r) {
    r.place_id = db.place_id[candidates.front().place];
    r.probability = candidates.front().probability;
    voter.candidates(LocalizeResult::kTopPlaces, top);
    r.top_place_count = static_cast<int>(top.size());
    for (std::size_t i = 0; i < top.size(); ++i) {
      r.top_places[i] = {db.place_id[top[i].place], top[i].probability};
    }
  }
};

Localizer::Localizer(const PlaceDbView& db, const FeatureConfig& features,
                     IntensityChannel intensity, const LocalizerConfig& config, PlaceVoter& voter,
                     int workers)
    : config_(config) {
  if (config_.batch_size < 1)
    throw std::invalid_argument("LocalizerConfig.batch_size must be >= 1");
  if (config_.max_candidates < 1) {
    throw std::invalid_argument("LocalizerConfig.max_candidates must be >= 1");
  }
  if (!(config_.time_budget_ms >= 0.0) || !std::isfinite(config_.time_budget_ms)) {
    throw std::invalid_argument("LocalizerConfig.time_budget_ms must be finite and >= 0 [ms]");
  }
  if (!(config_.vote_budget_share > 0.0 && config_.vote_budget_share <= 1.0)) {
    throw std::invalid_argument("LocalizerConfig.vote_budget_share must be in (0, 1]");
  }
  const DenseFallbackConfig& dense = config_.dense_fallback;
  if (!(dense.spacing_m > 0.0f) || !std::isfinite(dense.spacing_m)) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.spacing_m must be finite and > 0");
  }
  if (!(dense.accept_residual_m2 > 0.0)) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.accept_residual_m2 must be > 0");
  }
  if (dense.search_places < 0) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.search_places must be >= 0");
  }
  if (dense.probe_points < 1) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.probe_points must be >= 1");
  }
  if (!(dense.probe_residual_m2 > 0.0)) {
    throw std::invalid_argument("LocalizerConfig.dense_fallback.probe_residual_m2 must be > 0");
  }
  const FeatureConfig f = scan_features(features, config_);
  state_ = std::make_unique<State>(db, f, intensity, config_, voter, workers);
  if (state_->voting.dims() != descriptor_dims(DescriptorKind::kIshot, f) ||
      State::shot_section(state_->db).dims != kShotDims) {
    throw PlaceDbError("place database descriptor dims differ from the feature config",
                       "section table");
  }
  state_->prepared.reserve(config_.reserve_scan_points);
}

Localizer::~Localizer() = default;

LocalizeResult Localizer::localize(const Cloud& scan, std::span<const float> intensity_calibrated,
                                   const Eigen::Vector3f& viewpoint, platform::WorkerPool& pool) {
  State& s = *state_;
  LocalizeResult r;
  const int64_t t_start = platform::monotonic_ns();
  s.budget.start(t_start, config_.time_budget_ms, config_.vote_budget_share);
  s.prepare(scan, intensity_calibrated, viewpoint, pool);
  r.time_ms.prepare = ms_since(t_start);
  s.budget.begin_steps();

  // --- Voting on random batches (Sec. IV-E), verification in posterior order (Sec. IV-F).
  // Decided: the best place is verified; a failure rejects it in the voter (posterior 0, the
  // rest renormalised), so either another place now passes xi and is verified next, or voting
  // resumes on the remaining keypoints. Every keypoint used and undecided: the places by vote
  // score. At most max_candidates verifications per scan.
  const std::size_t n = s.prepared.keypoints.size();
  s.voting.start_scan(s.prepared, config_.seed);
  const std::size_t use =
      config_.max_keypoints > 0 ? std::min(n, static_cast<std::size_t>(config_.max_keypoints)) : n;
  r.keypoints = static_cast<int>(n);
  s.voter.reset();
  r.status = LocalizeStatus::kNoCandidate;
  std::size_t next = 0;  // position in the keypoint order of the next keypoint to describe
  while (r.candidates_tried < config_.max_candidates && !s.budget.expired(r.budget_exhausted)) {
    // After a rejection at least one more batch: the renormalised posterior of the first batch
    // alone would send the whole verification budget to its runners-up.
    if (r.candidates_tried > 0 && next < use && !s.budget.voting_over()) {
      s.voting.vote_batch(next, use, s.voter, pool, r);
    }
    const bool decided = s.voting.vote(next, use, s.voter, s.budget, pool, r);
    if (r.candidates_tried == 0) r.decided = decided;  // the first decision
    if (r.described == 0) {
      r.status = LocalizeStatus::kNoKeypoints;
      break;
    }
    const int budget = config_.max_candidates - r.candidates_tried;
    s.voter.candidates(decided ? 1 : static_cast<std::size_t>(budget), s.candidates);
    if (s.candidates.empty()) break;
    if (r.candidates_tried == 0) s.note_first_candidates(r);
    bool below_min = false;
    for (const PlaceScore& candidate : s.candidates) {
      if (candidate.probability < config_.min_probability) {
        below_min = true;
        break;
      }
      if (s.budget.expired(r.budget_exhausted)) break;
      if (s.verifier.verify(candidate, config_, pool, r, config_.probe_first)) {
        // No pose rather than one of two (or than an unchecked one).
        if (s.has_rival(candidate, config_, pool, r)) refuse_as_ambiguous(r);
        r.time_ms.total = ms_since(t_start);
        return r;
      }
      s.voter.reject(candidate.place);
    }
    // Undecided = every keypoint used (or voting's share of the budget), score order tried.
    if (!decided || below_min) break;
  }
  if (r.candidates_tried > 0) r.status = LocalizeStatus::kNotVerified;
  if (!r.success) {
    s.list_unverified();  // the fallback's to use (DenseFallbackConfig::rest_of_map) or not
    s.fallback.run(s.prepared, s.unverified, config_, s.verifier, s.budget, pool, r);
  }
  if (!r.success && r.budget_exhausted) r.status = LocalizeStatus::kBudgetExhausted;
  r.time_ms.total = ms_since(t_start);
  return r;
}

const PreparedCloud& Localizer::prepare_scan(const Cloud& scan,
                                             std::span<const float> intensity_calibrated,
                                             const Eigen::Vector3f& viewpoint,
                                             platform::WorkerPool& pool) {
  state_->prepare(scan, intensity_calibrated, viewpoint, pool);
  return state_->prepared;
}

bool Localizer::verify_candidates(std::span<const PlaceScore> candidates,
                                  platform::WorkerPool& pool, LocalizeResult& r) {
  if (state_->prepared.search == nullptr) {
    throw std::logic_error("Localizer::verify_candidates: call prepare_scan() first");
  }
  for (const PlaceScore& candidate : candidates) {
    if (candidate.place >= state_->db.place_count()) {
      throw std::out_of_range("Localizer::verify_candidates: place index " +
                              std::to_string(candidate.place) + " beyond the database");
    }
  }
  for (const PlaceScore& candidate : candidates) {
    if (state_->verifier.verify(candidate, config_, pool, r, config_.probe_first)) return true;
  }
  return false;
}

void Localizer::vote_all(const Cloud& scan, std::span<const float> intensity_calibrated,
                         const Eigen::Vector3f& viewpoint, platform::WorkerPool& pool,
                         std::vector<PlaceVote>& out) {
  State& s = *state_;
  s.prepare(scan, intensity_calibrated, viewpoint, pool);
  s.voting.vote_all(s.prepared, pool, out);
}

}  // namespace ishot::localizer
