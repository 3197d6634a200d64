#pragma once
// The paper's probabilistic voter (localizer/voting: VotingModel eq. 6, Voter eq. 5 with the
// keypoint-density normalisation and xi) behind the Localizer's PlaceVoter interface. Decided =
// a posterior above xi (15 %); then the candidates come in posterior order, otherwise (every
// keypoint used) by vote score, as Sec. IV-E says ("the places are checked by their voting
// scores"). Places = the database's, positions = their centres T_world_base.translation().
// Not thread-safe. add_votes/candidates allocate only while their buffers grow.
#include <vector>

#include "localizer/localize/place_voter.hpp"
#include "localizer/place_db/place_db.hpp"
#include "localizer/voting/voter.hpp"
#include "localizer/voting/voting_model.hpp"

namespace ishot::localizer {

class ModelVoter final : public PlaceVoter {
 public:
  // Throws VoterError / VotingModelError for a bad model or an empty database.
  ModelVoter(const VotingModel& model, const PlaceDbView& db, const VoterConfig& config = {});
  void reset() override;
  void add_votes(std::span<const PlaceVote> votes) override;
  [[nodiscard]] bool decided() const override { return voter_.decided(); }
  void reject(uint32_t place) override { voter_.reject(place); }
  void candidates(std::size_t max_candidates, std::vector<PlaceScore>& out) const override;

  [[nodiscard]] const Voter& voter() const noexcept { return voter_; }

 private:
  Voter voter_;
  std::vector<Vote> votes_;
  mutable std::vector<Candidate> candidates_;
};

}  // namespace ishot::localizer
