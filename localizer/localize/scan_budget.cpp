#include "localizer/localize/scan_budget.hpp"

#include <algorithm>

#include "platform/clock.hpp"

namespace ishot::localizer {

void ScanBudget::start(int64_t start_ns, double budget_ms, double vote_share) noexcept {
  deadline_ns_ = 0;
  vote_end_ns_ = 0;
  if (budget_ms > 0.0) {
    const double budget_ns = budget_ms * 1e6;
    deadline_ns_ = start_ns + static_cast<int64_t>(budget_ns);
    vote_end_ns_ = start_ns + static_cast<int64_t>(vote_share * budget_ns);
  }
}

void ScanBudget::begin_steps() noexcept {
  last_check_ns_ = platform::monotonic_ns();
  longest_step_ns_ = 0;
}

bool ScanBudget::expired(bool& exhausted) noexcept {
  if (deadline_ns_ > 0 && !exhausted) {
    const int64_t now = platform::monotonic_ns();
    longest_step_ns_ = std::max(longest_step_ns_, now - last_check_ns_);
    last_check_ns_ = now;
    if (now + longest_step_ns_ >= deadline_ns_) exhausted = true;
  }
  return exhausted;
}

bool ScanBudget::voting_over() const noexcept {
  return vote_end_ns_ > 0 && platform::monotonic_ns() >= vote_end_ns_;
}

}  // namespace ishot::localizer
