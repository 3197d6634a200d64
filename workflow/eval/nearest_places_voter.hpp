#pragma once
// The diagnostic voter of `eval-localization --verify-nearest`: instead of the voter's, the
// candidates are the places nearest the scan's ground truth, nearest first. A scan that fails
// this way fails in verification (place content, SHOT, grouping, ICP); one that succeeds here but
// not with the voter fails in the voting. Decided once a batch is voted, so verification starts
// at once. Not thread-safe; set_truth before each localize().
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "localizer/localize/place_voter.hpp"
#include "localizer/place_db/place_db.hpp"

namespace ishot::workflow {

class NearestPlacesVoter final : public localizer::PlaceVoter {
 public:
  explicit NearestPlacesVoter(const localizer::PlaceDbView& db);
  void set_truth(const Eigen::Vector3d& position_m) { truth_ = position_m; }

  void reset() override;
  void add_votes(std::span<const localizer::PlaceVote> /*votes*/) override { voted_ = true; }
  [[nodiscard]] bool decided() const override { return voted_; }
  void reject(uint32_t place) override;
  // The places not rejected, nearest the truth first, at most max_candidates, each score 1.
  void candidates(std::size_t max_candidates,
                  std::vector<localizer::PlaceScore>& out) const override;

 private:
  std::vector<Eigen::Vector3d> centres_;  // the places' base positions [m], map frame
  std::vector<uint8_t> rejected_;
  Eigen::Vector3d truth_ = Eigen::Vector3d::Zero();
  bool voted_ = false;
};

}  // namespace ishot::workflow
