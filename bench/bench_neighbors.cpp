// ICP's nearest-neighbour query, unbounded (nearest(q, 1), then the gate) against bounded by the
// gate (nearest_within), on a real scan: KITTI 00 scan 000000 cropped to 40 m and voxelized at
// 0.4 m as the target (a place), its own voxels as the queries moved by a small error (the true
// place: nearly every query has a neighbour within the gate) or by 6 m and 25 deg (a wrong
// place: most have none). Gate 1 m, ICP's max_correspondence_m. Both give the same inliers
// (tests/localizer/features/neighbors_test.cpp); the ratio of the two rows is the saving.
//   build/bench/bench_neighbors [--benchmark_repetitions=5]
// ISHOT_SHARED_DATA points at the shared data (default ../shared/data).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

#include <Eigen/Geometry>

#include "localizer/features/cloud.hpp"
#include "localizer/features/neighbors.hpp"
#include "localizer/features/voxel_grid.hpp"

namespace {

using namespace ishot::localizer;

constexpr float kGateM = 1.0f;

std::filesystem::path scan_path() {
  const char* env = std::getenv("ISHOT_SHARED_DATA");
  const std::filesystem::path root =
      env != nullptr && *env != '\0' ? std::filesystem::path(env) : ISHOT_SHARED_DATA_DEFAULT;
  return root / "real-scans/kitti00-start/velodyne/000000.bin";
}

struct Scene {
  Cloud target;
  std::vector<Eigen::Vector3f> near_queries, far_queries;
};

// nullptr when the scan is missing (the benchmarks then skip with a message).
const Scene* scene() {
  static const Scene* made = [] {
    std::ifstream file(scan_path(), std::ios::binary);
    if (!file) return static_cast<Scene*>(nullptr);
    Cloud raw;
    float v[4];
    while (file.read(reinterpret_cast<char*>(v), sizeof v)) {
      if (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] <= 40.0f * 40.0f) {
        raw.push_back(v[0], v[1], v[2], v[3]);
      }
    }
    auto* s = new Scene;
    voxelize(raw, {}, s->target);
    const Eigen::Isometry3f small = Eigen::Translation3f(0.15f, -0.1f, 0.05f) *
                                    Eigen::AngleAxisf(0.02f, Eigen::Vector3f::UnitZ());
    const Eigen::Isometry3f wrong =
        Eigen::Translation3f(6.0f, 2.0f, 0.0f) * Eigen::AngleAxisf(0.44f, Eigen::Vector3f::UnitZ());
    for (std::size_t i = 0; i < s->target.size(); ++i) {
      s->near_queries.push_back(small * s->target.point(i));
      s->far_queries.push_back(wrong * s->target.point(i));
    }
    return s;
  }();
  return made;
}

// state.range(0): 0 = the true place's queries, 1 = the wrong place's.
const std::vector<Eigen::Vector3f>* queries(benchmark::State& state, const Scene* s) {
  if (s == nullptr) {
    state.SkipWithError("KITTI scan 000000 not found (set ISHOT_SHARED_DATA)");
    return nullptr;
  }
  state.SetLabel(state.range(0) == 0 ? "true place" : "wrong place");
  return state.range(0) == 0 ? &s->near_queries : &s->far_queries;
}

void BM_NearestThenGate(benchmark::State& state) {
  const Scene* s = scene();
  const std::vector<Eigen::Vector3f>* q = queries(state, s);
  if (q == nullptr) return;
  const NeighborSearch search(s->target);
  std::vector<Neighbor> nn;
  const float gate2 = kGateM * kGateM;
  for (auto _ : state) {
    std::size_t inliers = 0;
    for (const Eigen::Vector3f& p : *q) {
      if (search.nearest(p, 1, nn) == 1 && nn[0].dist2_m2 <= gate2) ++inliers;
    }
    benchmark::DoNotOptimize(inliers);
    state.counters["inliers"] = static_cast<double>(inliers);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(q->size()));
}

void BM_NearestWithinGate(benchmark::State& state) {
  const Scene* s = scene();
  const std::vector<Eigen::Vector3f>* q = queries(state, s);
  if (q == nullptr) return;
  const NeighborSearch search(s->target);
  Neighbor hit;
  const float gate2 = kGateM * kGateM;
  for (auto _ : state) {
    std::size_t inliers = 0;
    for (const Eigen::Vector3f& p : *q) inliers += search.nearest_within(p, gate2, hit) ? 1 : 0;
    benchmark::DoNotOptimize(inliers);
    state.counters["inliers"] = static_cast<double>(inliers);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(q->size()));
}

// The radius query over the same tree walk (normals, ISS and the descriptors use it).
void BM_RadiusOneMetre(benchmark::State& state) {
  const Scene* s = scene();
  const std::vector<Eigen::Vector3f>* q = queries(state, s);
  if (q == nullptr) return;
  const NeighborSearch search(s->target);
  std::vector<Neighbor> found;
  for (auto _ : state) {
    std::size_t total = 0;
    for (const Eigen::Vector3f& p : *q) total += search.radius(p, kGateM, found);
    benchmark::DoNotOptimize(total);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(q->size()));
}

BENCHMARK(BM_NearestThenGate)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NearestWithinGate)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RadiusOneMetre)->Arg(0)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
