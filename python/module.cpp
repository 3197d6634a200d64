// _ishot: the compiled part of `import ishot` (python/ishot/__init__.py wraps it). Errors of bad
// input (missing or malformed files, bad arrays, a damaged database) are ishot.InputError, a
// ValueError, with the CLI's messages; a damaged database is its subclass ishot.PlaceDbError.
#include "python/bindings.hpp"

#include <algorithm>
#include <optional>
#include <string>
#include <thread>

#include <Eigen/Geometry>

#include "calib/trajectory.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "config/mount_yaml.hpp"
#include "config/vehicle_config.hpp"
#include "driver/decode/calibration.hpp"
#include "driver/io/pcap_reader.hpp"
#include "ishot/version.hpp"
#include "localizer/place_db/place_db.hpp"
#include "localizer/voting/voting_model.hpp"
#include "workflow/cloud_files.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::python {

py::object dict_from_json(const std::string& json) {
  return py::module_::import("json").attr("loads")(json);
}

int worker_count(int threads) {
  if (threads == 0) return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (threads < 1 || threads > 256)
    throw workflow::InputError("threads must be 0 (cores) or 1..256");
  return threads;
}

localizer::Cloud cloud_from_array(const py::handle& points, const std::string& what) {
  using Floats = py::array_t<float, py::array::c_style | py::array::forcecast>;
  const Floats a = Floats::ensure(points);
  if (!a || a.ndim() != 2 || a.shape(1) != 4) {
    std::string shape = a ? "shape (" : "no array";
    for (py::ssize_t d = 0; a && d < a.ndim(); ++d) {
      shape += (d ? ", " : "") + std::to_string(a.shape(d));
    }
    throw workflow::InputError(what + ": expected an N x 4 array (x, y, z [m], intensity), got " +
                               shape + (a ? ")" : ""));
  }
  const auto v = a.unchecked<2>();
  localizer::Cloud cloud;
  cloud.reserve(static_cast<std::size_t>(a.shape(0)));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) cloud.push_back(v(i, 0), v(i, 1), v(i, 2), v(i, 3));
  return cloud;
}

Eigen::Isometry3d pose_from_array(const py::handle& pose, const std::string& what) {
  using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;
  const Doubles a = Doubles::ensure(pose);
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4) {
    throw workflow::InputError(what + ": expected a 4 x 4 transform");
  }
  const Eigen::Matrix4d M =
      Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(a.data());
  // As a pose file's line is read (workflow/cloud_files.hpp): the same pose bits as the CLI.
  const std::optional<Eigen::Isometry3d> T =
      workflow::exact_isometry(M.topLeftCorner<3, 3>(), M.topRightCorner<3, 1>());
  if (!T || !(M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).isZero(1e-9)) {
    throw workflow::InputError(what +
                               ": not a rigid transform (rotation not orthonormal to 1e-3, "
                               "or the last row is not 0 0 0 1)");
  }
  return *T;
}

py::array_t<double> array_from_pose(const Eigen::Isometry3d& T) {
  py::array_t<double> out({4, 4});
  auto v = out.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) v(r, c) = T.matrix()(r, c);
  }
  return out;
}

}  // namespace ishot::python

PYBIND11_MODULE(_ishot, m) {
  namespace py = pybind11;
  using namespace ishot;
  m.doc() = "ishot's libraries for Python: decode captures, build maps, localize scans";
  m.attr("__version__") = ishot::version();

  static PyObject* const input_error =
      py::register_exception<workflow::InputError>(m, "InputError", PyExc_ValueError).ptr();
  py::register_exception<localizer::PlaceDbError>(m, "PlaceDbError", input_error);
  // The readers' own errors are bad input too: the same Python class, their messages.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const config::MountYamlError& e) {
      PyErr_SetString(input_error, e.what());
    } catch (const config::IntensityLutError& e) {
      PyErr_SetString(input_error, e.what());
    } catch (const config::VehicleConfigError& e) {
      PyErr_SetString(input_error, e.what());
    } catch (const localizer::VotingModelError& e) {
      PyErr_SetString(input_error, e.what());
    } catch (const driver::CalibrationError& e) {
      PyErr_SetString(input_error, e.what());
    } catch (const calib::TrajectoryError& e) {
      PyErr_SetString(input_error, e.what());
    } catch (const driver::PcapError& e) {
      PyErr_SetString(input_error, e.what());
    }
  });

  python::add_capture_functions(m);
  python::add_place_db(m);
  python::add_localizer(m);
}
