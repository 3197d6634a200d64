#include "config/intensity_lut_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>

#include "config/yaml_util.hpp"

namespace ishot::config {

namespace {
constexpr const char* kFormat = "ishot-intensity-lut";
}

void write_intensity_lut(const std::filesystem::path& path, const IntensityLut& lut) {
  std::ofstream out(path);
  if (!out) throw IntensityLutError(path.string() + ": cannot create the file");
  out << "# Per-beam intensity lookup table (docs/sim-sensor.md): lut[ring][raw] -> intensity in\n"
         "# [0, 1]; ring 0 = lowest beam; raw >= 100 (retro-reflective) -> 1.\n";
  out << "format: " << kFormat << "\nversion: " << kIntensityLutVersion
      << "\nbeams: " << lut.beams.size() << "\nbeam_index: ring\nlut:\n";
  char buf[32];
  for (const auto& row : lut.beams) {
    out << "  - [";
    for (std::size_t r = 0; r < row.size(); ++r) {
      std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(row[r]));
      out << (r == 0 ? "" : ", ") << buf;
    }
    out << "]\n";
  }
  out.flush();
  if (!out) throw IntensityLutError(path.string() + ": write failed");
}

IntensityLut parse_intensity_lut(const std::string& text, const std::string& source) {
  namespace yu = yaml_util;
  using E = IntensityLutError;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw E(source + ": not valid YAML: " + e.what());
  }
  yu::reject_unknown_keys<E>(root, {"format", "version", "beams", "beam_index", "lut"}, source);
  if (yu::scalar<std::string, E>(root, "format", source) != kFormat) {
    throw E(source + ": format: expected '" + std::string(kFormat) + "'");
  }
  if (yu::scalar<int, E>(root, "version", source) != kIntensityLutVersion) {
    throw E(source + ": version: only version 1 is supported");
  }
  const int beams = yu::scalar<int, E>(root, "beams", source);
  if (beams < 1 || beams > 128) throw E(source + ": beams: must be 1..128");
  if (const YAML::Node index = root["beam_index"]; index && index.as<std::string>() != "ring") {
    throw E(source + ": beam_index: only 'ring' is supported");
  }
  const YAML::Node rows = yu::require<E>(root, "lut", source);
  if (!rows.IsSequence() || static_cast<int>(rows.size()) != beams) {
    throw E(source + ": lut: expected " + std::to_string(beams) + " rows (one per beam)");
  }
  IntensityLut lut;
  lut.beams.resize(static_cast<std::size_t>(beams));
  for (std::size_t b = 0; b < rows.size(); ++b) {
    const std::string where = source + ": lut[" + std::to_string(b) + "]";
    if (!rows[b].IsSequence() || rows[b].size() != 256) throw E(where + ": expected 256 values");
    for (std::size_t r = 0; r < 256; ++r) {
      double v = 0.0;
      try {
        v = rows[b][r].as<double>();
      } catch (const YAML::Exception&) {
        throw E(where + "[" + std::to_string(r) + "]: not a number");
      }
      if (!std::isfinite(v) || v < 0.0 || v > 1.0) {
        throw E(where + "[" + std::to_string(r) + "]: must be in [0, 1]");
      }
      lut.beams[b][r] = static_cast<float>(v);
    }
  }
  return lut;
}

IntensityLut read_intensity_lut(const std::filesystem::path& path) {
  return parse_intensity_lut(yaml_util::read_text<IntensityLutError>(path), path.string());
}

}  // namespace ishot::config
