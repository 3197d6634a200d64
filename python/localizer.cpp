// ishot.Localizer: a place database, its voting model and the Localizer over them, as
// `ishot localize` sets them up (workflow::LocalizeSetup, the CLI's defaults), and localize() of
// points or of a recorded static scan.
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "platform/worker_pool.hpp"
#include "python/bindings.hpp"
#include "workflow/localize_setup.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/reports.hpp"

namespace ishot::python {

namespace {

struct Knobs {
  uint64_t seed = 1;
  int threads = 0;
  double xi = localizer::VoterConfig{}.xi;
  localizer::LocalizerConfig config = workflow::default_localizer_config();
};

class Localizer {
 public:
  Localizer(const std::string& db, const std::optional<std::string>& model,
            const std::optional<std::string>& intensity, const Knobs& knobs)
      : pool_(platform::ThreadFactory{}, {worker_count(knobs.threads), "ishot-loc", -1}) {
    workflow::check_localize_knobs(knobs.config, knobs.xi);
    localizer::LocalizerConfig config = knobs.config;
    config.seed = knobs.seed;
    localizer::VoterConfig voter;
    voter.xi = knobs.xi;
    setup_ = std::make_unique<workflow::LocalizeSetup>(db, model.value_or(""), config, pool_.size(),
                                                       voter);
    lut_ = workflow::read_lut_for(setup_->features, intensity.value_or(""));
  }

  py::object localize(const py::object& points, const std::optional<std::string>& mount) {
    workflow::ScanCloud scan;
    if (py::isinstance<py::str>(points) || py::hasattr(points, "__fspath__")) {
      workflow::ScanSource source;
      source.recording = std::string(py::str(py::module_::import("os").attr("fspath")(points)));
      source.mount = mount.value_or("");
      source.recording_option = "scan";
      {
        py::gil_scoped_release unlocked;
        scan = workflow::read_scan(source, lut_ ? &*lut_ : nullptr);
      }
      if (!scan.report.ok()) {
        const std::string warning = "the scan is flagged: " + scan.report.summary();
        if (PyErr_WarnEx(PyExc_RuntimeWarning, warning.c_str(), 1) != 0) {
          throw py::error_already_set();
        }
      }
    } else {
      if (mount) throw workflow::InputError("mount applies to a recording (a .pcap path)");
      if (lut_) {
        throw workflow::InputError("intensity applies to recordings (per-beam LUT), not points");
      }
      scan.cloud = cloud_from_array(points, "points");  // sensor frame, viewpoint at the origin
    }
    localizer::LocalizeResult r;
    {
      py::gil_scoped_release unlocked;
      const std::lock_guard lock(busy_);  // one scan at a time: the localizer's scratch is shared
      r = setup_->localizer->localize(scan.cloud, scan.intensity_calibrated, scan.viewpoint, pool_);
    }
    py::object d = dict_from_json(workflow::localize_result_json(r));
    d["T_map_base"] = array_from_pose(r.T_map_base);
    return d;
  }

 private:
  platform::WorkerPool pool_;
  std::unique_ptr<workflow::LocalizeSetup> setup_;
  std::optional<calib::IntensityLut> lut_;
  std::mutex busy_;
};

}  // namespace

void add_localizer(py::module_& m) {
  const Knobs d;
  py::class_<Localizer>(m, "Localizer",
                        "Global localization against a place database, set up as `ishot "
                        "localize` does (the same defaults: a 1000 ms budget; 0 = unbounded)")
      .def(py::init([](const std::string& db, const std::optional<std::string>& model,
                       const std::optional<std::string>& intensity, uint64_t seed, int threads,
                       double xi, int max_candidates, double time_budget_ms, double max_slack,
                       double min_constraint, double max_free_space_violation, int competitors,
                       bool search_every_scan, bool rest_of_map) {
             Knobs k;
             k.seed = seed;
             k.threads = threads;
             k.xi = xi;
             k.config.max_candidates = max_candidates;
             k.config.time_budget_ms = time_budget_ms;
             k.config.max_slack = max_slack;
             k.config.min_weakest_constraint = min_constraint;
             k.config.max_free_space_violation = max_free_space_violation;
             k.config.uniqueness.competitors = competitors;
             k.config.search_every_scan = search_every_scan;
             k.config.dense_fallback.rest_of_map = rest_of_map;
             return std::make_unique<Localizer>(db, model, intensity, k);
           }),
           py::arg("db"), py::arg("model") = py::none(), py::arg("intensity") = py::none(),
           py::kw_only(), py::arg("seed") = d.seed, py::arg("threads") = d.threads,
           py::arg("xi") = d.xi, py::arg("max_candidates") = d.config.max_candidates,
           py::arg("time_budget_ms") = d.config.time_budget_ms,
           py::arg("max_slack") = d.config.max_slack,
           py::arg("min_constraint") = d.config.min_weakest_constraint,
           py::arg("max_free_space_violation") = d.config.max_free_space_violation,
           py::arg("competitors") = d.config.uniqueness.competitors,
           py::arg("search_every_scan") = d.config.search_every_scan,
           py::arg("rest_of_map") = d.config.dense_fallback.rest_of_map)
      .def("localize", &Localizer::localize, py::arg("points"), py::arg("mount") = py::none(),
           "One scan: an N x 4 array (x, y, z [m], intensity) in the sensor's frame, or the path "
           "of a recorded static scan (.pcap; mount: its mount YAML, default beside it). A dict "
           "as `ishot localize --json` prints it, plus T_map_base (4 x 4).");
}

}  // namespace ishot::python
