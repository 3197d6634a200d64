#pragma once
// The CLI11 options of posed cloud sequences (workflow/posed_clouds.hpp): the same for
// `build-map` and for the queries of `eval-localization` and `eval-descriptors`.
#include <string>

#include "workflow/posed_clouds.hpp"

namespace CLI {
class App;
}  // namespace CLI

namespace ishot::tools {

// `prefix` "" gives --clouds/--poses/--frame-ids/--only, "query-" gives --query-clouds/...
void add_posed_cloud_options(CLI::App& cmd, workflow::PosedCloudOptions& o,
                             const std::string& prefix);
void add_cloud_format_options(CLI::App& cmd, workflow::CloudFormatOptions& o);

}  // namespace ishot::tools
