// ishot.PlaceDb (a memory-mapped place database; its arrays are views of the mapping, no copies)
// and ishot.build_map (a database from posed clouds in memory, as `ishot build-map --clouds`).
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "localizer/place_db/place_db.hpp"
#include "platform/worker_pool.hpp"
#include "python/bindings.hpp"
#include "workflow/cloud_map.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/reports.hpp"

namespace ishot::python {

namespace {

class PlaceDb {
 public:
  explicit PlaceDb(const std::string& path)
      : path_(path), db_((workflow::require_file(path, "PlaceDb"), path)) {}

  [[nodiscard]] py::object info() const {
    return dict_from_json(workflow::place_db_json(db_, path_));
  }
  [[nodiscard]] const localizer::PlaceDbView& view() const noexcept { return db_.view(); }

 private:
  std::string path_;
  localizer::MappedPlaceDb db_;
};

// A read-only numpy view of `values` (rows of `width`), kept alive by `owner`.
template <typename T>
py::array view_of(std::span<const T> values, std::size_t width, const py::object& owner) {
  std::vector<py::ssize_t> shape{static_cast<py::ssize_t>(values.size() / width)};
  if (width > 1) shape.push_back(static_cast<py::ssize_t>(width));
  py::array a(py::dtype::of<T>(), shape, {}, values.data(), owner);
  a.attr("setflags")(py::arg("write") = false);  // the mapping is read-only
  return a;
}

py::dict places(const py::object& self) {
  const localizer::PlaceDbView& v = self.cast<const PlaceDb&>().view();
  py::dict d;
  d["id"] = view_of(v.place_id, 1, self);
  d["center_t_ns"] = view_of(v.place_center_t_ns, 1, self);
  py::array pose = view_of(v.place_pose, 12, self);
  d["pose"] = pose.attr("reshape")(-1, 3, 4);            // T_world_base [R | t]
  d["keypoints"] = view_of(v.place_keypoints, 2, self);  // first, count
  d["voxels"] = view_of(v.place_voxels, 2, self);        // first, count
  return d;
}

py::dict voxels(const py::object& self) {
  const localizer::PlaceDbView& v = self.cast<const PlaceDb&>().view();
  py::dict d;
  d["x"] = view_of(v.voxel_x, 1, self);
  d["y"] = view_of(v.voxel_y, 1, self);
  d["z"] = view_of(v.voxel_z, 1, self);
  d["intensity"] = view_of(v.voxel_intensity, 1, self);
  d["nx"] = view_of(v.voxel_nx, 1, self);
  d["ny"] = view_of(v.voxel_ny, 1, self);
  d["nz"] = view_of(v.voxel_nz, 1, self);
  return d;
}

py::dict keypoints(const py::object& self) {
  const localizer::PlaceDbView& v = self.cast<const PlaceDb&>().view();
  py::dict d;
  d["x"] = view_of(v.keypoint_x, 1, self);
  d["y"] = view_of(v.keypoint_y, 1, self);
  d["z"] = view_of(v.keypoint_z, 1, self);
  d["place"] = view_of(v.keypoint_place, 1, self);
  return d;
}

py::dict build_map(const py::sequence& clouds, const py::sequence& poses, const std::string& out,
                   float place_spacing_m, float place_window_m, float intensity_scale,
                   float range_m, const std::optional<std::vector<long>>& frames,
                   const std::optional<std::vector<double>>& times, int threads,
                   const std::string& source) {
  const std::size_t n = clouds.size();
  if (poses.size() != n) {
    throw workflow::InputError("build_map: " + std::to_string(n) + " clouds but " +
                               std::to_string(poses.size()) + " poses");
  }
  if ((frames && frames->size() != n) || (times && times->size() != n)) {
    throw workflow::InputError("build_map: frames and times need one value per cloud");
  }
  auto read = std::make_shared<std::vector<localizer::Cloud>>();
  workflow::CloudSequence seq;
  for (std::size_t i = 0; i < n; ++i) {
    read->push_back(cloud_from_array(clouds[i], "clouds[" + std::to_string(i) + "]"));
    seq.T_world_sensor.push_back(pose_from_array(poses[i], "poses[" + std::to_string(i) + "]"));
    seq.frame.push_back(frames ? (*frames)[i] : static_cast<long>(i));
    seq.t_s.push_back(times ? (*times)[i] : static_cast<double>(i));
  }
  seq.read = [read](std::size_t i) { return read->at(i); };
  seq.source = source;
  workflow::CloudMapConfig config;
  config.path.spacing_m = place_spacing_m;
  config.path.window_m = place_window_m;
  config.intensity_scale = intensity_scale;
  config.range_m = range_m;
  const int workers = worker_count(threads);
  workflow::CloudMap map;
  {
    py::gil_scoped_release unlocked;
    platform::WorkerPool pool(platform::ThreadFactory{}, {workers, "ishot-map", -1});
    map = workflow::build_cloud_map(seq, config, pool);
    localizer::write_place_db(map.db, out);
  }
  py::dict d;
  d["file"] = out;
  d["clouds"] = n;
  d["places"] = map.stats.places;
  d["voxels"] = map.stats.voxels;
  d["keypoints"] = map.stats.keypoints;
  d["fit_level_m2"] = map.fit_level_m2 ? py::cast(*map.fit_level_m2) : py::none();
  return d;
}

}  // namespace

void add_place_db(py::module_& m) {
  py::class_<PlaceDb>(m, "PlaceDb",
                      "A place database (ishot build-map), memory-mapped after every section's "
                      "checksum was verified. Its arrays are read-only views of the file.")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def("info", &PlaceDb::info, "What `ishot db-info --json` prints, as a dict")
      .def("__len__", [](const PlaceDb& db) { return db.view().place_count(); })
      .def_property_readonly("places", &places,
                             "dict of arrays: id (N,), center_t_ns (N,), pose (N, 3, 4) "
                             "T_world_base [R | t] in m, keypoints and voxels (N, 2): first, count")
      .def_property_readonly("voxels", &voxels,
                             "dict of (M,) arrays: x, y, z [m, world], intensity (raw), nx, ny, nz "
                             "(unit normal, 0 where none)")
      .def_property_readonly("keypoints", &keypoints,
                             "dict of (K,) arrays: x, y, z [m, world], place (its place id)");
  const workflow::CloudMapConfig defaults;
  m.def("_build_map", &build_map, py::arg("clouds"), py::arg("poses"), py::arg("out"),
        py::arg("place_spacing_m") = defaults.path.spacing_m,
        py::arg("place_window_m") = defaults.path.window_m,
        py::arg("intensity_scale") = defaults.intensity_scale,
        py::arg("range_m") = defaults.range_m, py::arg("frames") = py::none(),
        py::arg("times") = py::none(), py::arg("threads") = 0, py::arg("source") = "python",
        "The place database of posed clouds (ishot.build_map wraps it)");
}

}  // namespace ishot::python
