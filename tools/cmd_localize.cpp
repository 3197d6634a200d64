// ishot localize: one scan (a recording of a static scan, or a cloud file) against the place
// database (paper Sec. IV; docs/localization.md).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include <Eigen/Geometry>

#include "platform/worker_pool.hpp"
#include "tools/commands.hpp"
#include "tools/localize_options.hpp"
#include "workflow/map_inputs.hpp"
#include "workflow/pictures.hpp"
#include "workflow/reports.hpp"

namespace ishot::tools {

namespace {

namespace fs = std::filesystem;

struct Options {
  std::string db, model, intensity, mount, scan, cloud, cloud_format = "kitti";
  uint64_t seed = 1;
  LocalizeOptions localize;  // --xi, --max-candidates
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool json = false;
  std::string plot;  // --plot PNG
};

void run(const Options& o) {
  if (o.threads < 1 || o.threads > 256) throw workflow::InputError("--threads must be 1..256");
  localizer::LocalizerConfig config = o.localize.config;
  config.seed = o.seed;
  platform::WorkerPool pool(platform::ThreadFactory{}, {o.threads, "ishot-loc", -1});
  localizer::VoterConfig voter_config;
  voter_config.xi = o.localize.xi;
  workflow::LocalizeSetup setup(o.db, o.model, config, pool.size(), voter_config);
  const std::optional<calib::IntensityLut> lut =
      workflow::read_lut_for(setup.features, o.intensity);

  const workflow::ScanCloud scan = workflow::read_scan(
      {o.scan, o.mount, o.cloud, o.cloud_format, "SCAN"}, lut ? &*lut : nullptr);
  if (!scan.report.ok()) {
    std::fprintf(stderr, "localize: warning: the scan is flagged:\n%s\n",
                 scan.report.summary().c_str());
  }
  const localizer::LocalizeResult r =
      setup.localizer->localize(scan.cloud, scan.intensity_calibrated, scan.viewpoint, pool);
  if (!o.plot.empty()) {
    const std::string name = fs::path(o.scan.empty() ? o.cloud : o.scan).filename().string();
    workflow::write_localize_picture(setup.db.view(), scan.cloud, r, std::nullopt, o.plot, name);
  }
  if (o.json) {
    std::puts(workflow::localize_result_json(r).c_str());
  } else {
    const Eigen::Vector3d t = r.T_map_base.translation();
    const Eigen::Quaterniond q(r.T_map_base.linear());
    std::printf(
        "%s: place %u (p = %.3f), pose x %.3f y %.3f z %.3f m, q (%.4f %.4f %.4f %.4f), "
        "ICP residual %.4f m^2, fitness %.3f m^2; %d/%d keypoints described, %d "
        "candidates; %.0f ms\n",
        localizer::to_string(r.status), r.place_id, r.probability, t.x(), t.y(), t.z(), q.x(),
        q.y(), q.z(), q.w(), r.icp_residual_m2, r.icp_fitness_m2, r.described, r.keypoints,
        r.candidates_tried, r.time_ms.total);
    if (!r.success && r.candidates_tried > 0) {
      const localizer::Refusals& f = r.refused;
      std::printf(
          "refused by: no start %d (no consistent cluster / search pose), probe %d, ICP %d "
          "(not converged, inliers, fitness), residual %d, degenerate %d, free space %d\n",
          f.no_start, f.probe, f.icp, f.residual, f.degenerate, f.free_space);
    }
  }
  if (!r.success) throw CLI::RuntimeError(1);
}

}  // namespace

void add_localize_command(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "localize",
      "Global localization of one static scan (paper Sec. IV): ISS-BR keypoints in random "
      "batches of 16, ISHOT 2-NN votes into the place posterior until a place passes xi = 15 %, "
      "then that place is verified: SHOT correspondences, geometric consistency grouping and "
      "point-to-plane ICP (accepted below eps_ICP), after a 12-step probe ICP on 1000 scan "
      "voxels has not ruled it out; a place that fails is ruled out and voting "
      "goes on; without a decision after every keypoint, the places by vote score; at most 120 "
      "verifications. A scan with fewer than 60 keypoints that fails them all has the same "
      "places verified again with SHOT at one voxel per metre, ICP accepted only below 0.005 m^2 "
      "(JSON \"dense_fallback\": true), and then a correlative search of its walls and poles over "
      "yaw and +-12 m around each place's centre, ICP from its best poses under the same gate "
      "(\"searched\": true too). Any other scan that fails gets that search too, both sides "
      "levelled by their ground, ICP accepted below 0.03 m^2 or 5 times the map's fit level, "
      "whichever is lower (\"searched\": true). Still failing, the places not verified "
      "follow, each verified, densely verified and searched in turn (--no-rest-of-map: not). "
      "A pose whose ICP leaves a direction "
      "almost unconstrained is refused, and so is a scan that one of the voter's next three "
      "places over 10 m away also accepts, 3 m or 15 deg off (status \"ambiguous\"). Every "
      "accepted pose must be free-space consistent: at most 8 % of the place's points in view may "
      "lie where the scan saw through (\"free_space_violation\"). Every refusal is counted at the "
      "gate that stopped it (\"refused\": no_start, probe, icp, residual, degenerate, "
      "free_space; printed for a scan that is not localized). A scan whose time budget "
      "(--time-budget-ms, 1000 ms by default) ran out before a pose was accepted says "
      "\"budget_exhausted\": true. Exit code 0 localized, 1 not, 2 "
      "bad input");
  cmd->add_option("--db", o->db, "Place database (ishot build-map)")->required();
  cmd->add_option("--model", o->model,
                  "Voting model YAML (ishot fit-model); without it plain vote counting");
  cmd->add_option("--intensity", o->intensity,
                  "Intensity LUT YAML; required when the map uses ISHOT-C");
  cmd->add_option("--mount", o->mount,
                  "Mount YAML of the scan (default: SCAN.mount.yaml or mount.yaml beside it)");
  cmd->add_option("SCAN", o->scan, "Recording of one static scan (.pcap)");
  cmd->add_option("--cloud", o->cloud, "A cloud file instead (sensor frame)");
  cmd->add_option("--cloud-format", o->cloud_format, "kitti, pcd or ply")->capture_default_str();
  add_localize_options(*cmd, o->localize);
  cmd->add_option("--seed", o->seed, "Keypoint order seed (same seed, same pose)")
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "Worker threads")->capture_default_str();
  cmd->add_option("--plot", o->plot,
                  "Also a top-down picture (PNG): the map around the accepted pose and the vote's "
                  "top places, the scan at that pose, status, gates, refusals");
  cmd->add_flag(
      "--json", o->json,
      "Print {success, pose: [x y z qx qy qz qw] (map frame, m), place_id, probability, "
      "icp_residual [m^2], time_ms: {prepare, describe, match, vote, verify, icp, total}}");
  cmd->callback([o] {
    try {
      run(*o);
    } catch (const CLI::RuntimeError&) {
      throw;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "ishot localize: error: %s\n", e.what());
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace ishot::tools
