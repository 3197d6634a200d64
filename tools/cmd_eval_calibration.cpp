// ishot eval-calibration: learned intensity tables against the truth
// (docs/intensity-calibration.md).
#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>
#include <string>

#include "calib/intensity_evaluation.hpp"
#include "calib/intensity_histogram.hpp"
#include "config/intensity_lut_yaml.hpp"
#include "tools/commands.hpp"

namespace ishot::tools {

void add_eval_calibration_command(CLI::App& app) {
  struct Options {
    std::string learned, truth, observed;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "eval-calibration",
      "Mean absolute error of learned intensity tables against true ones on the [0, 1] scale, "
      "weighted by the raw values the drive observed (LEARNED.observed.csv or --observed), else "
      "over raw 0..100");
  cmd->add_option("learned", o->learned, "Learned LUT (ishot calibrate-intensity --out)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("truth", o->truth, "True LUT (e.g. DIR/truth/intensity.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--observed", o->observed,
                  "Observed raw histogram (default: the .observed.csv beside LEARNED, if any)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--json", o->json, "One JSON object on stdout");
  cmd->callback([o] {
    const calib::IntensityLut learned = config::read_intensity_lut(o->learned);
    const calib::IntensityLut truth = config::read_intensity_lut(o->truth);
    std::filesystem::path hist_path = o->observed;
    if (hist_path.empty()) {
      const auto beside = calib::observed_histogram_path(o->learned);
      if (std::filesystem::exists(beside)) hist_path = beside;
    }
    calib::ObservedHistogram hist;
    if (!hist_path.empty()) hist = calib::read_observed_histogram(hist_path, learned.beams.size());
    const calib::CalibrationError e =
        calib::evaluate_intensity_lut(learned, truth, hist_path.empty() ? nullptr : &hist);
    if (o->json) {
      const nlohmann::ordered_json j{
          {"mean_abs_error", e.mean_abs_error},
          {"per_beam", e.per_beam},
          {"weighted_by", e.weighted_by_observed ? "observed" : "raw_0_100"}};
      std::puts(j.dump().c_str());
      return;
    }
    std::printf("mean abs error   %.4f (on [0, 1], %s)\n", e.mean_abs_error,
                e.weighted_by_observed ? ("weighted by " + hist_path.string()).c_str()
                                       : "raw 0..100 equally");
    for (std::size_t b = 0; b < e.per_beam.size(); ++b) {
      std::printf("beam %2zu          %.4f\n", b, e.per_beam[b]);
    }
  });
}

}  // namespace ishot::tools
