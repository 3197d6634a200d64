// ishot fit-model: the voting-precision model (paper Sec. IV-D, eq. 6, Fig. 4) from training
// scans with ground truth: every keypoint's ISHOT matched against the database as localize does,
// each vote's (tau, voted place centre, true position) -> per tau bin lambda and sigma.
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "config/mount_yaml.hpp"
#include "config/voting_model_yaml.hpp"
#include "localizer/voting/voting_model.hpp"
#include "platform/worker_pool.hpp"
#include "tools/commands.hpp"
#include "tools/localize_options.hpp"
#include "workflow/map_inputs.hpp"

namespace ishot::tools {

namespace {

struct Options {
  std::string db, intensity, out;
  std::vector<std::string> scans;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
};

void run(const Options& o) {
  std::vector<workflow::ScanSet> sets;
  for (const std::string& s : o.scans) sets.push_back(workflow::read_scan_set(s, "--scans"));
  if (o.threads < 1 || o.threads > 256) throw workflow::InputError("--threads must be 1..256");
  platform::WorkerPool pool(platform::ThreadFactory{}, {o.threads, "ishot-fit", -1});
  workflow::LocalizeSetup setup(o.db, "", localizer::LocalizerConfig{}, pool.size());
  const std::optional<calib::IntensityLut> lut =
      workflow::read_lut_for(setup.features, o.intensity);
  const localizer::PlaceDbView& db = setup.db.view();
  std::vector<localizer::TrainingVote> training;
  std::vector<localizer::PlaceVote> votes;
  std::size_t scans = 0, total = 0;
  for (const workflow::ScanSet& set : sets) total += set.scans.size();
  for (const workflow::ScanSet& set : sets) {
    for (const workflow::GroundTruthScan& g : set.scans) {
      const workflow::ScanCloud scan = workflow::assemble_scan_cloud(
          set.pcap(g), config::read_mount_yaml(set.mount(g)), lut ? &*lut : nullptr);
      setup.localizer->vote_all(scan.cloud, scan.intensity_calibrated, scan.viewpoint, pool, votes);
      for (const localizer::PlaceVote& v : votes) {
        training.push_back(
            {v.tau, db.T_world_base(v.place).translation(), g.T_world_base.translation()});
      }
      std::fprintf(stderr, "\rfit-model: scan %zu/%zu, %zu votes", ++scans, total, training.size());
    }
  }
  std::fprintf(stderr, "\n");
  localizer::VotingModel model = localizer::fit_voting_model(training, localizer::FitConfig{});
  model.descriptor = localizer::voting_section(setup.features.intensity);
  config::write_voting_model_yaml(o.out, model);
  std::printf("fit-model: %zu scans, %zu votes, d_max %.1f m -> %s\n", scans, training.size(),
              model.d_max_m, o.out.c_str());
  std::printf("%-12s %8s %8s %10s %10s\n", "tau <", "votes", "lambda", "sigma m", "cdf rms");
  for (const localizer::VotingBin& b : model.bins) {
    std::printf("%-12.3f %8llu %8.4f %10.3f %10.4f\n", b.tau_max,
                static_cast<unsigned long long>(b.votes), b.lambda, b.sigma_m, b.cdf_rms_error);
  }
}

}  // namespace

void add_fit_model_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "fit-model",
      "Fit the voting-precision model (paper Sec. IV-D, eq. 6): every keypoint of every training "
      "scan described and matched (2-NN, tau = NNDR) against the database; per tau bin (<0.5, "
      "0.5-0.707, 0.707-0.866, 0.866-0.922, 0.922-0.975, 0.975-1) the distances [m] from the "
      "voted place centre to the scan's true position fitted by a half-normal + uniform CDF. "
      "Exit code 2 on bad input");
  cmd->add_option("--db", o->db, "Place database (ishot build-map)")->required();
  cmd->add_option("--scans", o->scans,
                  "Training scan set folders (scan_NNN.pcap, ground_truth.csv, mount.yaml)")
      ->required()
      ->expected(1, -1);
  cmd->add_option("--intensity", o->intensity, "Intensity LUT YAML (needed for an ISHOT-C map)");
  cmd->add_option("--out", o->out, "Model YAML to write")->required();
  cmd->add_option("--threads", o->threads, "Worker threads")->capture_default_str();
  cmd->callback([o] {
    try {
      run(*o);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "\nishot fit-model: error: %s\n", e.what());
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace ishot::tools
