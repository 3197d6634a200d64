#pragma once
// The wall-clock budget of one localize() (LocalizerConfig::time_budget_ms): checked between
// steps (a voting batch, a verification, a rival, a fallback place, a search pose). A step is not
// begun when one as long as the longest of the scan so far would end past the deadline, so a scan
// overruns only by a step longer than all before it. Not thread-safe (the localizing thread's).
#include <cstdint>

namespace ishot::localizer {

class ScanBudget {
 public:
  // A new scan begun at start_ns (monotonic): budget_ms = 0 is unbounded; voting may take
  // vote_share of the budget.
  void start(int64_t start_ns, double budget_ms, double vote_share) noexcept;
  // The scan is prepared: the steps are timed from now.
  void begin_steps() noexcept;

  // The budget is spent (and stays so for this scan): sets `exhausted` when it runs out. Each
  // call ends a step.
  bool expired(bool& exhausted) noexcept;
  // Voting has had its share of the budget.
  [[nodiscard]] bool voting_over() const noexcept;

 private:
  int64_t deadline_ns_ = 0;  // monotonic; 0 = no time budget
  int64_t vote_end_ns_ = 0;  // 0 = voting unbounded
  int64_t last_check_ns_ = 0;
  int64_t longest_step_ns_ = 0;
};

}  // namespace ishot::localizer
