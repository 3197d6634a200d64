#pragma once
// The voting model file (YAML) <-> VotingModel, written by `ishot fit-model`, read by the voter:
//   format: ishot-voting-model
//   version: 1
//   descriptor: ishot
//   d_max_m: 410
//   bins:
//     - {tau_max: 0.5, lambda: 0.97, sigma_m: 4.2, votes: 1830, cdf_rms_error: 0.008}
//     ...
// Strict: unknown keys anywhere, missing keys and out-of-range values are refused with a message
// "<file>: <key>: <why>". Setup-time I/O: throws localizer::VotingModelError.
#include <filesystem>
#include <string>

#include "localizer/voting/voting_model.hpp"

namespace ishot::config {

inline constexpr int kVotingModelYamlVersion = 1;

void write_voting_model_yaml(const std::filesystem::path& path,
                             const localizer::VotingModel& model);
[[nodiscard]] std::string format_voting_model_yaml(const localizer::VotingModel& model);
[[nodiscard]] localizer::VotingModel parse_voting_model_yaml(const std::string& text,
                                                             const std::string& source);
[[nodiscard]] localizer::VotingModel read_voting_model_yaml(const std::filesystem::path& path);

}  // namespace ishot::config
