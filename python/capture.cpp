// ishot.decode and ishot.info: a capture file through driver::CaptureReplay, as `ishot decode`
// and `ishot info` replay it (the same defaults).
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "driver/decode/sensor.hpp"
#include "driver/io/capture_replay.hpp"
#include "python/bindings.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/reports.hpp"

namespace ishot::python {

namespace {

// One row of a decoded frame: the CSV columns of `ishot decode`.
struct FramePoint {
  float x, y, z;  // m, sensor frame: x forward, y left, z up
  uint8_t intensity;
  uint8_t ring;
  uint16_t azimuth_cdeg;
  int64_t t_ns;  // host clock
  uint8_t return_flags;
};

driver::CaptureReplayConfig replay_config(const std::string& path,
                                          const std::optional<std::string>& calibration,
                                          const std::optional<std::string>& model) {
  workflow::require_file(path, "capture");
  driver::CaptureReplayConfig config;
  if (calibration) {
    workflow::require_file(*calibration, "calibration");
    config.calibration = *calibration;
  }
  if (model) {
    config.model = driver::parse_sensor_model(*model);
    if (!config.model) throw workflow::InputError("model: unknown sensor model '" + *model + "'");
  }
  return config;
}

py::list decode(const std::string& path, const std::optional<std::string>& calibration,
                const std::optional<std::string>& model) {
  const driver::CaptureReplayConfig config = replay_config(path, calibration, model);
  std::vector<std::pair<uint64_t, std::vector<FramePoint>>> frames;
  driver::CaptureSummary summary;
  {
    py::gil_scoped_release unlocked;
    driver::CaptureReplay replay(path, config);
    summary = replay.run([&](uint64_t index, const driver::PointCloud& c) {
      std::vector<FramePoint> points(c.size());
      for (std::size_t i = 0; i < c.size(); ++i) {
        points[i] = {
            c.x[i],    c.y[i],           c.z[i], c.intensity_raw[i], c.ring[i], c.azimuth_cdeg[i],
            c.t_ns[i], c.return_flags[i]};
      }
      frames.emplace_back(index, std::move(points));
    });
  }
  if (summary.points_dropped > 0) {
    const std::string warning = std::to_string(summary.points_dropped) +
                                " points did not fit the frame buffer and are not in the frames";
    if (PyErr_WarnEx(PyExc_RuntimeWarning, warning.c_str(), 1) != 0) throw py::error_already_set();
  }
  py::list out;
  for (auto& [index, points] : frames) {
    const auto n = static_cast<py::ssize_t>(points.size());
    out.append(py::make_tuple(index, array_owning(std::move(points), {n})));
  }
  return out;
}

py::object info(const std::string& path, const std::optional<std::string>& calibration,
                const std::optional<std::string>& model) {
  const driver::CaptureReplayConfig config = replay_config(path, calibration, model);
  driver::CaptureSummary summary;
  {
    py::gil_scoped_release unlocked;
    driver::CaptureReplay replay(path, config);
    summary = replay.run({});
  }
  return dict_from_json(workflow::capture_summary_json(summary));
}

}  // namespace

void add_capture_functions(py::module_& m) {
  PYBIND11_NUMPY_DTYPE_EX(FramePoint, x, "x", y, "y", z, "z", intensity, "intensity", ring, "ring",
                          azimuth_cdeg, "azimuth_cdeg", t_ns, "t_ns", return_flags, "return");
  m.def("_decode", &decode, py::arg("path"), py::arg("calibration") = py::none(),
        py::arg("model") = py::none(),
        "[(frame index, structured array)] per sensor rotation (ishot.decode wraps it)");
  m.def("info", &info, py::arg("path"), py::arg("calibration") = py::none(),
        py::arg("model") = py::none(),
        "What is in a capture, as `ishot info --json` prints it: packets per kind, sensor model "
        "and why, return mode, rpm, rotations, frames, duration_s, gaps, encoder.");
}

}  // namespace ishot::python
