#pragma once
// The localizer's settings (localizer.hpp): voting, verification and its gates, the uniqueness
// test, the dense fallback and correlative search, and the time budget. Units in the names.
#include <cstddef>
#include <cstdint>

#include "localizer/features/cloud.hpp"
#include "localizer/icp/point_to_plane.hpp"
#include "localizer/match/matcher.hpp"
#include "localizer/verify/consistency_grouping.hpp"
#include "localizer/verify/correlative_search.hpp"
#include "localizer/verify/correspondences.hpp"
#include "localizer/verify/free_space.hpp"

namespace ishot::localizer {

// The second try of a keypoint-poor scan (open terrain, one long plain wall): with a few dozen
// ISS-BR keypoints there are not 8 consistent SHOT correspondences in any place, the right one
// included. When such a scan fails, the places it verified are verified again, in the same order,
// with SHOT at one voxel per spacing_m cell of the scan instead of its keypoints (each place
// keypoint's nearest scan descriptor is its correspondence), and ICP is accepted only with the
// stricter residual: these scenes constrain a pose weakly, and look-alike wall-and-terrain
// places fit at ~0.01 m^2 where the true pose fits at ~0.001 (docs/localization.md).
// Still failing, the first search_places of those places get a correlative search of the scan's
// vertical structure around their centre (localizer/verify/correlative_search.hpp): from each
// of its poses a probe ICP on probe_points scan voxels, and the full ICP from the probes whose
// residual is at most probe_residual_m2 (or the acceptance's residual gate, when that is looser),
// accepted as above. The fallback's acceptance has no
// fitness test (place_verifier.hpp: Acceptance).
struct DenseFallbackConfig {
  int below_keypoints = 60;               // scans with fewer keypoints get it (0 = never)
  float spacing_m = 1.0f;                 // one scan voxel (with a normal) per cell of this size
  double accept_residual_m2 = 0.005;      // ICP residual gate on top of converged + inlier ratio
  int search_places = 120;                // places searched, in verification order (0 = no search)
  CorrelativeSearchConfig search;         // its poses: 4 per place within +-12 m of the centre
  IcpConfig probe{.max_iterations = 12};  // only the pose and residual of a probe are used
  int probe_points = 1000;                // every k-th scan voxel, at most this many
  double probe_residual_m2 = 0.015;       // probes above this (or the gate) are dropped
  // The fallback's first round (Localizer: the dense verification of the first first_dense
  // places tried, the search of the first first_searches), before both go over the rest. On the
  // development seeds the dense fallback found its pose at place 1-22 in 7 of 8 scans, the
  // search at place 0-6 in 6 of 9 (of 120).
  int first_dense = 20;
  int first_searches = 8;
  // Then the rest of the map: every place not verified yet, in the voter's order (those it gave
  // no probability after them, by index), each verified, densely verified (a keypoint-poor scan)
  // and searched in turn. A scan of a few dozen keypoints votes almost at random: on the
  // development seeds 5 of the 8 scans that failed everything were localized when the places
  // nearest their truth were verified, which the 120 voted ones did not hold. Only scans that
  // failed everything above get here, so it changes no pose found before it (its places may
  // still be the rivals of one found near the end of the verified places).
  bool rest_of_map = true;
};

// The uniqueness of a pose the verification accepted: the voter's next `competitors` best
// places that were not tried yet are verified too, with the same gates. One that accepts the
// scan at a pose more than distinct_m or distinct_deg from the first means the scan fits two
// places (a site that repeats a building's design, a row of identical containers): the scan is
// refused as ambiguous, since either pose may be the wrong one. Places whose centre lies within
// near_m of the accepted pose are no rivals: they see the same spot and would confirm it, at the
// cost of a full ICP each.
struct UniquenessConfig {
  int competitors = 3;         // 0 = no test
  double near_m = 10.0;        // rivals' centres lie farther than this from the accepted pose
  double distinct_m = 3.0;     // a rival's pose this far from the accepted one: ambiguous ...
  double distinct_deg = 15.0;  // ... or turned this much
};

struct LocalizerConfig {
  int batch_size = 16;    // keypoints described and matched per voting step (Sec. V-C)
  uint64_t seed = 1;      // keypoint order; the same seed gives the same pose bit for bit
  int max_keypoints = 0;  // > 0: use at most this many (the first in the random order)
  // Verifications per scan, at most. On the paper scenario the voter's ranking misses the right
  // place in the top 20 for 10 of 130 scans (all keypoints voted), which it then finds at ranks
  // 21-60 (9 scans) and ~100 (1): 20 -> 120 took success from 87.7 % to 95.4 % with no new wrong
  // pose; only scans that fail take longer (docs/localization.md). The dense fallback verifies
  // the same places once more.
  int max_candidates = 120;
  double min_probability = 0.0;            // candidates below this posterior are not verified
  float max_range_m = kDescriptionRangeM;  // scan range cut around the viewpoint (paper Sec. IV-B)
  CorrespondenceConfig correspondences;    // SHOT scan vs place (k = 1, no NNDR filter)
  // Min cluster 8 (Sec. V-C). Looser than GroupingConfig's own 1.2 m / 0.6 m because ICP refines
  // the pose and decides: on the paper scenario 1.2/0.6 -> 4/2 m took success from 73 % to 88 %
  // at the same median time and no more wrong poses (docs/localization.md).
  GroupingConfig grouping{.consensus_resolution_m = 4.0f, .inlier_distance_m = 2.0f};
  IcpConfig icp;  // accepted = the eps_ICP test (docs/icp.md)
  // Free-space consistency of an accepted ICP pose (localizer/verify/free_space.hpp): refused
  // when more than max_free_space_violation of the place's points in the scan's view lie where
  // the scan looked through. 1 = not tested.
  FreeSpaceConfig free_space;
  double max_free_space_violation = 0.08;
  // ... and tighter for a pose that fits loosely: refused when that share times the ICP residual
  // in units of the map's stored fit level (localize/fit_level.hpp) is above this. A true pose
  // either fits near the map's level (the real yard's, which look through up to 7.5 % of their
  // place) or, fitting loosely (parts the map never saw), hardly contradicts what the map saw;
  // a look-alike stretch does both. Not tested for a map without a fit level, or with no
  // free-space test; 0 = not tested. 0.1: above every true pose of the development data (at
  // most 0.075), below their wrong search poses (0.165-0.178; one at 0.025 is the slack gate's;
  // how it was chosen: docs/results.md).
  double max_loose_free_space = 0.1;
  // An ICP pose whose inliers leave a direction almost unconstrained (IcpResult::
  // weakest_constraint below this: a corridor, a pole beside one wall) is refused: ICP slides
  // along it, and a look-alike stretch fits as well as the true one.
  double min_weakest_constraint = 0.003;
  // A pose that fits loosely and is held weakly is a look-alike's. Its slack = the ICP residual
  // in units of the map's stored fit level (localize/fit_level.hpp), over the weakest
  // constraint: the squared distance, in the map's own noise units, that the pose may slide
  // along its weakest direction before the residual doubles. A true pose either fits near the
  // map's level (the scan sees what the map saw) or, fitting loosely (new objects, a changed
  // site), is held firmly in every direction. Above this the pose is refused (counted as
  // degenerate). Not tested for a map without a fit level; 0 = not tested. 250: below every
  // wrong pose of the development seeds, above nearly all of their true ones (how it was
  // chosen and what it costs: docs/results.md).
  double max_slack = 250.0;
  UniquenessConfig uniqueness;
  MatcherConfig matcher;
  DenseFallbackConfig dense_fallback;
  // The correlative search of dense_fallback also for scans with enough keypoints that failed
  // every verification (a scan far off the mapped route, facing another way: its SHOT
  // correspondences hold a handful of right ones), both sides levelled by their ground. Its
  // ICP is accepted with this residual gate, converged, inliers >= icp's ratio and the
  // free-space test; no fitness test (it counts what the map never saw).
  bool search_every_scan = true;
  double search_accept_residual_m2 = 0.03;
  // With a map that stores its own fit level (localize/fit_level.hpp: how well its places fit
  // each other), that gate is tightened to this times the level where that is lower: a clean
  // sensor's map (the simulator's, ~0.0015-0.005 m^2) gets a gate near its own true fits. 5 =
  // the smallest whole ratio that accepts every true search pose of the development sets (the
  // demo's gator 1 at 4.4 times its map's level; the BALM yard's at most 1.0). 0 = the fixed
  // gate always.
  double search_accept_fit_ratio = 5.0;
  // Wall-clock budget of one localize() [ms], 0 = unbounded. Checked before every voting batch,
  // verification, rival, dense-fallback place, searched place and search pose; a step is not
  // begun when one as long as the longest of the scan so far would end past the deadline, so
  // only a step longer than all before it overruns (by its excess). On expiry the result is the
  // pose accepted so far, if any, else status kBudgetExhausted; never a pose that failed a
  // gate. A scan whose uniqueness check is cut short gives no pose either.
  double time_budget_ms = 0.0;
  // With a time budget, voting ends at this share of it, decided or not, and the places are
  // verified by vote score as when every keypoint is used: an undecided scan with 400
  // keypoints spends ~1 s matching them alone, and would leave nothing for verification.
  double vote_budget_share = 0.5;
  // Working memory sized and paged in at construction for scans of up to this many points, so
  // the first scan costs what the others cost (growing it during the first scan added ~400 ms).
  // A VLP-16 scan of two mount rotations has 570-620 k points on the simulated site; a larger
  // scan grows it. 0 = grown by the first scans.
  std::size_t reserve_scan_points = 700'000;
  // Cheap rejection first: each verification's ICP starts with the probe (DenseFallbackConfig::
  // probe, on at most probe_points scan voxels, from the grouping's transform), and a candidate
  // whose probe ends above the probe gate gets no full ICP. Most candidates fail; a probe matches
  // 12 x 1,000 points where the full ICP matches 30 x 6,000 and then every scan voxel. false =
  // the full ICP for every grouped candidate.
  bool probe_first = true;
};

}  // namespace ishot::localizer
