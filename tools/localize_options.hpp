#pragma once
// CLI11 options over the localizer's knobs (workflow::default_localizer_config underneath).
#include "localizer/localize/localizer.hpp"
#include "localizer/voting/voter.hpp"
#include "workflow/localize_setup.hpp"

namespace CLI {
class App;
}  // namespace CLI

namespace ishot::tools {

// The localizer knobs that `localize` and `eval-localization` share, and their options
// (--xi, --max-candidates, with range checks and the defaults shown in --help).
struct LocalizeOptions {
  // The verification knobs below write into it; its time budget starts at the vehicle's
  // default (config::kVehicleTimeBudgetMs), the library's is unbounded.
  localizer::LocalizerConfig config = workflow::default_localizer_config();
  double xi = localizer::VoterConfig{}.xi;
};
void add_localize_options(CLI::App& cmd, LocalizeOptions& o);

}  // namespace ishot::tools
