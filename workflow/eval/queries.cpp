#include "workflow/eval/queries.hpp"

#include <memory>

#include "config/mount_yaml.hpp"

namespace ishot::workflow {

std::vector<QuerySet> read_query_sets(const QueryInputs& in, const calib::IntensityLut* lut) {
  if (in.scans.empty() && in.clouds.clouds.empty()) {
    throw InputError("give --scans DIR... and/or --query-clouds DIR with --query-poses FILE");
  }
  if (lut != nullptr && !in.clouds.clouds.empty()) {
    throw InputError("--intensity applies to recordings (per-beam LUT), not --query-clouds");
  }
  std::vector<QuerySet> sets;
  const auto add_set = [&sets](const std::string& name, const std::string& option) {
    for (const QuerySet& other : sets) {
      if (other.name == name) {
        throw InputError(option + ": two sets named " + name +
                         " (the folder name is the result key)");
      }
    }
    sets.push_back({name, {}});
    return &sets.back();
  };
  for (const std::string& dir : in.scans) {
    // Shared by the loaders, which outlive this function.
    const auto set = std::make_shared<const ScanSet>(read_scan_set(dir, "--scans"));
    QuerySet* q = add_set(set->name, "--scans");
    for (const GroundTruthScan& g : set->scans) {
      q->queries.push_back({g.scan, g.T_world_base, [set, g, lut] {
                              return assemble_scan_cloud(
                                  set->pcap(g), config::read_mount_yaml(set->mount(g)), lut);
                            }});
    }
  }
  if (!in.clouds.clouds.empty()) {
    QuerySet* q = add_set(query_set_name(in.clouds, in.clouds_name), "--query-clouds");
    const CloudFormat format = parse_cloud_format(in.format.cloud_format);
    for (const PosedCloudFile& c : list_posed_clouds(in.clouds, in.format, "query-")) {
      q->queries.push_back(
          {static_cast<int>(c.frame), c.T_world_sensor, posed_cloud_loader(c, format)});
    }
  }
  return sets;
}

}  // namespace ishot::workflow
