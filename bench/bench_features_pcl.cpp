// Our feature stages vs PCL's, side by side on the same input and thread count (PCL is a
// reference only; this program and tests/pcl are the only code that includes it).
// Input: KITTI 00 scan 000000 (real-scans/kitti00-start, PROVENANCE.md) cropped to 40 m, our
// 0.4 m voxels, our normals, our ISS-BR keypoints (tests/pcl/pcl_scan.hpp). Each stage runs
// `--repeats` times per thread count, alternating ours and PCL so both see the same machine
// load; the table gives the medians and PCL/ours from the same run.
// Fairness: PCL's compute() builds its k-d tree every call, so our timings include building our
// NeighborSearch too; both get the same radius, the same normals and the same keypoints, and
// ISS runs with PCL's algorithm (density_radius_m = 0, min_l3_over_l1 = 0).
// Options: bench_features_pcl --help.
#include <pcl/console/print.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/shot_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/keypoints/iss_3d.h>
#include <pcl/search/kdtree.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <unistd.h>

#include "localizer/features/fpfh.hpp"
#include "localizer/features/iss.hpp"
#include "localizer/features/shot.hpp"
#include "tests/pcl/pcl_scan.hpp"

namespace {

using namespace ishot::localizer;
using namespace ishot::pcl_check;

constexpr float kRangeM = 40.0f;
constexpr float kDescriptorRadiusM = 7.0f;

double median_ms(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double cpu_now_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

// Wall-clock and process CPU time of one call. CPU time is what the shared, loaded machine
// disturbs least; with 2 threads it is the total work, not the latency.
struct Time {
  double wall_ms, cpu_ms;
};
Time time_call(const std::function<void()>& fn) {
  const double cpu0 = cpu_now_ms();
  const auto start = std::chrono::steady_clock::now();
  fn();
  const double wall =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return {wall, cpu_now_ms() - cpu0};
}

struct Row {
  std::string stage;
  int threads;
  double ours_ms, pcl_ms;          // wall, median
  double ours_cpu_ms, pcl_cpu_ms;  // process CPU, median
  std::string note;
};

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

}  // namespace

int main(int argc, char** argv) {
  // libgomp's idle threads spin for a while after each of PCL's parallel regions (its default
  // wait policy), and on 2 cores that spinning took the second core from our 2-thread runs that
  // follow (our CPU time rose from 20 to 27 ms on ISHOT; PCL's times did not change with the
  // passive policy). libgomp reads the policy when it is loaded, so the bench runs itself again
  // with OMP_WAIT_POLICY=passive unless the caller chose a policy.
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    setenv("OMP_WAIT_POLICY", "passive", 1);
    execv("/proc/self/exe", argv);
    std::perror("bench_features_pcl: re-running with OMP_WAIT_POLICY=passive failed");
  }
  int repeats = 5;
  std::string only;
  int only_threads = 0;
  std::filesystem::path file = std::filesystem::path(ISHOT_SHARED_DATA_DEFAULT) /
                               "real-scans/kitti00-start/velodyne/000000.bin";
  if (const char* env = std::getenv("ISHOT_SHARED_DATA"); env != nullptr && *env != '\0') {
    file = std::filesystem::path(env) / "real-scans/kitti00-start/velodyne/000000.bin";
  }
  CLI::App app{
      "Our feature stages vs PCL's on one KITTI scan cropped to 40 m, same input and thread "
      "count (1 and 2); prints medians and PCL/ours as a Markdown table."};
  app.add_option("--repeats", repeats, "timed runs per stage and side (medians reported)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--scan", file, "KITTI .bin scan (float32 x, y, z, reflectance)")
      ->check(CLI::ExistingFile)
      ->capture_default_str();
  app.add_option("--only", only, "only the stages whose name contains this text");
  app.add_option("--threads", only_threads, "only this thread count (1 or 2)")
      ->check(CLI::Range(1, 2));
  CLI11_PARSE(app, argc, argv);
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);

  ishot::platform::ThreadFactory factory;
  ishot::platform::WorkerPool setup_pool(factory, {.workers = 1, .name = "bench-setup"});
  const PreparedScan scan = prepare_scan(file, kRangeM, setup_pool);
  Keypoints keypoints;
  {
    const NeighborSearch search(scan.voxels);
    detect_iss(scan.voxels, search, scan.normals, IssConfig{}, setup_pool, keypoints);
  }
  Cloud voxels_all;  // every voxel, the normals' input
  voxelize(scan.raw, VoxelGridConfig{}, voxels_all);

  // PCL copies of the same data.
  const auto raw_xyzi = to_pcl_xyzi(scan.raw);
  const auto all_xyz = to_pcl(voxels_all);
  const auto surface = to_pcl(scan.voxels);
  const auto surface_rgb = to_pcl_rgb(scan.voxels);
  const auto normals = to_pcl(scan.normals);
  const auto keys = select(*surface, keypoints);
  const auto keys_rgb = select(*surface_rgb, keypoints);

  std::printf(
      "scan %s: %zu points within %.0f m, %zu voxels (%zu with a normal), %zu ISS-BR "
      "keypoints; descriptor radius %.0f m; %d repeats; OMP_WAIT_POLICY=%s; load average %s\n",
      file.filename().c_str(), scan.raw.size(), kRangeM, voxels_all.size(), scan.voxels.size(),
      keypoints.size(), kDescriptorRadiusM, repeats, std::getenv("OMP_WAIT_POLICY"),
      load_average().c_str());

  IssConfig iss;  // PCL's algorithm with our default radii and thresholds
  iss.density_radius_m = 0.0f;
  iss.min_l3_over_l1 = 0.0f;
  ShotConfig shot;
  shot.radius_m = kDescriptorRadiusM;
  IshotConfig ishot;
  ishot.shot = shot;
  ishot.intensity_scale = 1.0f;  // KITTI reflectance in [0, 1]
  FpfhConfig fpfh;
  fpfh.radius_m = kDescriptorRadiusM;
  fpfh.pcl_compatible = true;  // PCL's weighting (the same work either way)

  std::vector<Row> rows;
  for (const int threads : {1, 2}) {
    if (only_threads != 0 && threads != only_threads) continue;
    ishot::platform::WorkerPool pool(factory, {.workers = threads, .name = "bench"});
    const auto nthreads = static_cast<unsigned>(threads);
    struct Stage {
      const char* name;
      std::function<void()> ours, pcl;
      const char* note;
    };
    VoxelGridScratch voxel_scratch;
    Cloud voxel_out;
    Normals normal_out;
    Keypoints iss_out;
    DescriptorBlock block;
    const std::vector<Stage> stages = {
        {"voxel grid 0.4 m",
         [&] { voxelize(scan.raw, VoxelGridConfig{}, voxel_out, voxel_scratch); },
         [&] {
           pcl::VoxelGrid<pcl::PointXYZI> grid;
           grid.setInputCloud(raw_xyzi);
           grid.setLeafSize(0.4f, 0.4f, 0.4f);
           pcl::PointCloud<pcl::PointXYZI> out;
           grid.filter(out);
         },
         "single-threaded on both sides"},
        {"normals r 1 m",
         [&] {
           const NeighborSearch search(voxels_all);
           estimate_normals(voxels_all, search, Eigen::Vector3f::Zero(), NormalConfig{}, pool,
                            normal_out);
         },
         [&] {
           pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimation(nthreads);
           estimation.setInputCloud(all_xyz);
           estimation.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
           estimation.setRadiusSearch(1.0);
           pcl::PointCloud<pcl::Normal> out;
           estimation.compute(out);
         },
         "NormalEstimationOMP"},
        {"ISS 2.4 m + border",
         [&] {
           const NeighborSearch search(scan.voxels);
           detect_iss(scan.voxels, search, scan.normals, iss, pool, iss_out);
         },
         [&] {
           pcl::ISSKeypoint3D<pcl::PointXYZ, pcl::PointXYZ, pcl::Normal> detector;
           detector.setInputCloud(surface);
           detector.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
           detector.setSalientRadius(iss.salient_radius_m);
           detector.setNonMaxRadius(iss.non_max_radius_m);
           detector.setThreshold21(iss.gamma_21);
           detector.setThreshold32(iss.gamma_32);
           detector.setMinNeighbors(iss.min_neighbors);
           detector.setBorderRadius(iss.border_radius_m);
           detector.setAngleThreshold(iss.border_angle_rad);
           detector.setNormals(normals);
           detector.setNumberOfThreads(nthreads);
           pcl::PointCloud<pcl::PointXYZ> out;
           detector.compute(out);
         },
         "ISSKeypoint3D, our normals"},
        {"ISHOT 1344",
         [&] {
           const NeighborSearch search(scan.voxels);
           compute_ishot(scan.voxels, scan.normals, search, keypoints, ishot, pool, block);
         },
         [&] {
           pcl::SHOTColorEstimationOMP<pcl::PointXYZRGB, pcl::Normal, pcl::SHOT1344> estimation(
               true, true, nthreads);
           estimation.setInputCloud(keys_rgb);
           estimation.setSearchSurface(surface_rgb);
           estimation.setInputNormals(normals);
           estimation.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZRGB>>());
           estimation.setRadiusSearch(kDescriptorRadiusM);
           pcl::PointCloud<pcl::SHOT1344> out;
           estimation.compute(out);
         },
         "SHOTColorEstimationOMP, gray RGB"},
        {"SHOT 352",
         [&] {
           const NeighborSearch search(scan.voxels);
           compute_shot(scan.voxels, scan.normals, search, keypoints, shot, pool, block);
         },
         [&] {
           pcl::SHOTEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::SHOT352> estimation(nthreads);
           estimation.setInputCloud(keys);
           estimation.setSearchSurface(surface);
           estimation.setInputNormals(normals);
           estimation.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
           estimation.setRadiusSearch(kDescriptorRadiusM);
           pcl::PointCloud<pcl::SHOT352> out;
           estimation.compute(out);
         },
         "SHOTEstimationOMP"},
        {"FPFH 33",
         [&] {
           const NeighborSearch search(scan.voxels);
           compute_fpfh(scan.voxels, scan.normals, search, keypoints, fpfh, pool, block);
         },
         [&] {
           pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> estimation(
               nthreads);
           estimation.setInputCloud(keys);
           estimation.setSearchSurface(surface);
           estimation.setInputNormals(normals);
           estimation.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
           estimation.setRadiusSearch(kDescriptorRadiusM);
           pcl::PointCloud<pcl::FPFHSignature33> out;
           estimation.compute(out);
         },
         "FPFHEstimationOMP"},
    };
    for (const Stage& stage : stages) {
      if (std::string(stage.name).find(only) == std::string::npos) continue;
      stage.ours();  // warm-up: first-touch allocations, caches
      stage.pcl();
      std::vector<double> ours_ms, pcl_ms, ours_cpu, pcl_cpu;
      for (int r = 0; r < repeats; ++r) {
        const Time ours = time_call(stage.ours);
        const Time theirs = time_call(stage.pcl);
        ours_ms.push_back(ours.wall_ms);
        ours_cpu.push_back(ours.cpu_ms);
        pcl_ms.push_back(theirs.wall_ms);
        pcl_cpu.push_back(theirs.cpu_ms);
      }
      rows.push_back({stage.name, threads, median_ms(ours_ms), median_ms(pcl_ms),
                      median_ms(ours_cpu), median_ms(pcl_cpu), stage.note});
      std::fprintf(stderr, "  %s, %d thread(s): ours %.2f ms, PCL %.2f ms\n", stage.name, threads,
                   rows.back().ours_ms, rows.back().pcl_ms);
    }
  }

  std::printf(
      "\n| stage | threads | ours ms | PCL ms | PCL/ours | ours CPU ms | PCL CPU ms | PCL/ours CPU "
      "| PCL class |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const Row& row : rows) {
    std::printf("| %s | %d | %.2f | %.2f | %.1f | %.2f | %.2f | %.1f | %s |\n", row.stage.c_str(),
                row.threads, row.ours_ms, row.pcl_ms, row.pcl_ms / row.ours_ms, row.ours_cpu_ms,
                row.pcl_cpu_ms, row.pcl_cpu_ms / row.ours_cpu_ms, row.note.c_str());
  }
  std::printf("\nload average at the end: %s\n", load_average().c_str());
  return 0;
}
