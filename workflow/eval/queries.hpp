#pragma once
// The queries of an evaluation (eval-localization, eval-descriptors): static scans of recorded
// scan sets and/or posed clouds, each with its ground truth and a loader that reads it only when
// it is evaluated. Every file is checked when the sets are read, before any work.
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "calib/intensity_lut.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/posed_clouds.hpp"

namespace ishot::workflow {

struct Query {
  int scan = 0;  // the scan's number in its set, or the cloud's frame number
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::function<ScanCloud()> load;
};
struct QuerySet {
  std::string name;  // the result key: the folder's name, or --query-name
  std::vector<Query> queries;
};

// Where the queries come from (the options --scans, --query-clouds, --query-poses, ...).
struct QueryInputs {
  std::vector<std::string> scans;  // recorded scan set folders
  PosedCloudOptions clouds;        // posed query clouds (--query-*)
  std::string clouds_name;         // their set key (empty: the folder's name)
  CloudFormatOptions format;
};

// The sets in the order given, recordings first. `lut` (may be null) calibrates the recordings'
// intensity and must outlive the loaders; it does not apply to clouds (InputError). Two sets with
// one name, or no set at all, are an InputError.
[[nodiscard]] std::vector<QuerySet> read_query_sets(const QueryInputs& in,
                                                    const calib::IntensityLut* lut);

}  // namespace ishot::workflow
