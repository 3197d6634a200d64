#include "config/voting_model_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string_view>

#include "config/yaml_util.hpp"

namespace ishot::config {

using localizer::VotingBin;
using localizer::VotingModel;

namespace {

constexpr const char* kFormat = "ishot-voting-model";
using E = localizer::VotingModelError;

template <typename T>
T scalar(const YAML::Node& map, const std::string& key, const std::string& where) {
  return yaml_util::scalar<T, E>(map, key, where);
}

double finite(const YAML::Node& map, const std::string& key, const std::string& where) {
  const double v = scalar<double>(map, key, where);
  if (!std::isfinite(v)) throw E(where + "." + key + ": not finite");
  return v;
}

// Shortest text that reads back to the same double (std::to_chars), so files stay readable.
std::string number(double v) {
  char buf[40];
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, result.ptr);
}

}  // namespace

std::string format_voting_model_yaml(const VotingModel& model) {
  model.validate();
  std::ostringstream out;
  out << "# Voting-precision model (ISHOT paper eq. 6, Fig. 4): per tau bin [previous tau_max,\n"
         "# tau_max), the distance d between voted place and true position has the density\n"
         "# lambda * HN(d; sigma_m) + (1 - lambda) / d_max_m, fitted on the CDF of training "
         "votes.\n";
  out << "format: " << kFormat << "\nversion: " << kVotingModelYamlVersion << "\n";
  out << "descriptor: " << model.descriptor << "\n";
  out << "d_max_m: " << number(model.d_max_m) << "\nbins:\n";
  for (const VotingBin& b : model.bins) {
    out << "  - {tau_max: " << number(b.tau_max) << ", lambda: " << number(b.lambda)
        << ", sigma_m: " << number(b.sigma_m) << ", votes: " << b.votes
        << ", cdf_rms_error: " << number(b.cdf_rms_error) << "}\n";
  }
  return out.str();
}

void write_voting_model_yaml(const std::filesystem::path& path, const VotingModel& model) {
  const std::string text = format_voting_model_yaml(model);
  std::ofstream out(path);
  if (!out) throw E(path.string() + ": cannot create the file");
  out << text;
  out.flush();
  if (!out) throw E(path.string() + ": write failed");
}

VotingModel parse_voting_model_yaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw E(source + ": not valid YAML: " + e.what());
  }
  yaml_util::reject_unknown_keys<E>(root, {"format", "version", "descriptor", "d_max_m", "bins"},
                                    source);
  if (scalar<std::string>(root, "format", source) != kFormat) {
    throw E(source + ": format: expected '" + std::string(kFormat) + "'");
  }
  if (scalar<int>(root, "version", source) != kVotingModelYamlVersion) {
    throw E(source + ": version: only version 1 is supported");
  }
  VotingModel model;
  model.descriptor = scalar<std::string>(root, "descriptor", source);
  model.d_max_m = finite(root, "d_max_m", source);
  const YAML::Node bins = root["bins"];
  if (!bins) throw E(source + ": missing key 'bins'");
  if (!bins.IsSequence() || bins.size() == 0) throw E(source + ": bins: expected a list of bins");
  for (std::size_t k = 0; k < bins.size(); ++k) {
    const std::string where = source + ": bins[" + std::to_string(k) + "]";
    const YAML::Node n = bins[k];
    yaml_util::reject_unknown_keys<E>(n, {"tau_max", "lambda", "sigma_m", "votes", "cdf_rms_error"},
                                      where);
    VotingBin b;
    b.tau_max = finite(n, "tau_max", where);
    b.lambda = finite(n, "lambda", where);
    b.sigma_m = finite(n, "sigma_m", where);
    const auto votes = scalar<int64_t>(n, "votes", where);
    if (votes < 0) throw E(where + ".votes: must be >= 0");
    b.votes = static_cast<uint64_t>(votes);
    b.cdf_rms_error = finite(n, "cdf_rms_error", where);
    model.bins.push_back(b);
  }
  try {
    model.validate();
  } catch (const localizer::VotingModelError& e) {
    throw E(source + ": " + e.what());
  }
  return model;
}

VotingModel read_voting_model_yaml(const std::filesystem::path& path) {
  return parse_voting_model_yaml(yaml_util::read_text<E>(path), path.string());
}

}  // namespace ishot::config
