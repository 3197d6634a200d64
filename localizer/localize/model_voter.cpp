#include "localizer/localize/model_voter.hpp"

namespace ishot::localizer {

namespace {

Voter make_voter(const VotingModel& model, const PlaceDbView& db, const VoterConfig& config) {
  std::vector<PlacePosition> positions(db.place_count());
  std::vector<uint32_t> keypoints(db.place_count());
  for (std::size_t p = 0; p < db.place_count(); ++p) {
    positions[p] = db.T_world_base(p).translation();
    keypoints[p] = static_cast<uint32_t>(db.keypoint_count(p));
  }
  return Voter(model, positions, keypoints, config);
}

}  // namespace

ModelVoter::ModelVoter(const VotingModel& model, const PlaceDbView& db, const VoterConfig& config)
    : voter_(make_voter(model, db, config)) {}

void ModelVoter::reset() { voter_.reset(); }

void ModelVoter::add_votes(std::span<const PlaceVote> votes) {
  votes_.resize(votes.size());
  for (std::size_t i = 0; i < votes.size(); ++i) votes_[i] = {votes[i].place, votes[i].tau};
  voter_.add_votes(votes_);
}

void ModelVoter::candidates(std::size_t max_candidates, std::vector<PlaceScore>& out) const {
  if (voter_.decided()) {
    voter_.candidates(max_candidates, candidates_);
  } else {
    voter_.candidates_by_score(max_candidates, candidates_);
  }
  out.clear();
  for (const Candidate& c : candidates_) {
    if (c.probability > 0.0 || c.score > 0.0) out.push_back({c.place, c.probability});
  }
}

}  // namespace ishot::localizer
