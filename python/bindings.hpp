#pragma once
// The parts of the _ishot module (module.cpp composes them) and what they share: numpy arrays in
// and out, and the workflow's JSON reports as Python dicts (the CLI's --json, key for key).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"

namespace ishot::python {

namespace py = pybind11;

void add_capture_functions(py::module_& m);  // decode, info
void add_place_db(py::module_& m);           // PlaceDb, build_map
void add_localizer(py::module_& m);          // Localizer

// json.loads of one of workflow/reports.hpp's texts.
[[nodiscard]] py::object dict_from_json(const std::string& json);

// An N x 4 array-like (x, y, z [m], intensity) as a cloud; copied, the cloud is a structure of
// arrays. Throws InputError naming `what` on another shape.
[[nodiscard]] localizer::Cloud cloud_from_array(const py::handle& points, const std::string& what);

// A 4 x 4 rigid transform, re-orthonormalised as a pose file's line is; throws InputError
// naming `what` when it is not one (rotation orthonormal to 1e-3, last row 0 0 0 1, finite).
[[nodiscard]] Eigen::Isometry3d pose_from_array(const py::handle& pose, const std::string& what);
[[nodiscard]] py::array_t<double> array_from_pose(const Eigen::Isometry3d& T);

// `threads` 0: the machine's cores; else checked to 1..256.
[[nodiscard]] int worker_count(int threads);

// A 1-D or N-D array that owns `values` (moved into it, no copy).
template <typename T>
[[nodiscard]] py::array_t<T> array_owning(std::vector<T>&& values, std::vector<py::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(values));
  py::capsule free(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, owned->data(), free);
}

}  // namespace ishot::python
