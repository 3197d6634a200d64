#include "localizer/features/voxel_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <tuple>

#include "tests/support/counting_allocator.hpp"

namespace ishot::localizer {
namespace {

struct Sum {
  double x = 0, y = 0, z = 0, i = 0;
  int n = 0;

  void add(const Sum& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    i += o.i;
    n += o.n;
  }
};

// Both references: which points count, their leaf key (k, j, i: the output order), and the means.
using LeafKey = std::tuple<int64_t, int64_t, int64_t>;
bool finite_point(const Cloud& in, std::size_t p) {
  return std::isfinite(in.x[p]) && std::isfinite(in.y[p]) && std::isfinite(in.z[p]) &&
         std::isfinite(in.intensity[p]);
}
LeafKey leaf_key(const Cloud& in, std::size_t p, double leaf) {
  return {static_cast<int64_t>(std::floor(in.z[p] / leaf)),
          static_cast<int64_t>(std::floor(in.y[p] / leaf)),
          static_cast<int64_t>(std::floor(in.x[p] / leaf))};
}
Sum point_sum(const Cloud& in, std::size_t p) {
  return {in.x[p], in.y[p], in.z[p], in.intensity[p], 1};
}
Cloud means(const std::map<LeafKey, Sum>& leaves) {
  Cloud out;
  for (const auto& [key, s] : leaves) {
    out.push_back(static_cast<float>(s.x / s.n), static_cast<float>(s.y / s.n),
                  static_cast<float>(s.z / s.n), static_cast<float>(s.i / s.n));
  }
  return out;
}

// Plain reference: a std::map keyed (k, j, i), which iterates in the documented output order.
Cloud reference_voxelize(const Cloud& in, float leaf_size_m) {
  const double leaf = leaf_size_m;  // the leaf is the float the caller gave
  std::map<LeafKey, Sum> leaves;
  for (std::size_t p = 0; p < in.size(); ++p) {
    if (finite_point(in, p)) leaves[leaf_key(in, p, leaf)].add(point_sum(in, p));
  }
  return means(leaves);
}

// Plain reference of the exact summation order (voxel_grid.hpp): runs of consecutive finite
// points in one leaf, never across a block of kVoxelBlock input points, each summed from 0.0 in
// input order, then added to their leaf in input order. Its output must equal ours bit for bit.
Cloud reference_by_runs(const Cloud& in, float leaf_size_m) {
  const double leaf = leaf_size_m;
  std::map<LeafKey, Sum> leaves;
  for (std::size_t begin = 0; begin < in.size(); begin += kVoxelBlock) {
    const std::size_t end = std::min(in.size(), begin + kVoxelBlock);
    bool open = false;
    LeafKey key;
    Sum run;
    for (std::size_t p = begin; p < end; ++p) {
      if (!finite_point(in, p)) continue;
      const LeafKey here = leaf_key(in, p, leaf);
      if (!open || here != key) {
        if (open) leaves[key].add(run);
        open = true;
        key = here;
        run = Sum{};
      }
      run.add(point_sum(in, p));
    }
    if (open) leaves[key].add(run);
  }
  return means(leaves);
}

void expect_bit_equal(const Cloud& ours, const Cloud& ref, const std::string& what) {
  ASSERT_EQ(ours.size(), ref.size()) << what;
  for (std::size_t l = 0; l < ref.size(); ++l) {
    ASSERT_EQ(ours.x[l], ref.x[l]) << what << ", voxel " << l;
    ASSERT_EQ(ours.y[l], ref.y[l]) << what << ", voxel " << l;
    ASSERT_EQ(ours.z[l], ref.z[l]) << what << ", voxel " << l;
    ASSERT_EQ(ours.intensity[l], ref.intensity[l]) << what << ", voxel " << l;
  }
}

void expect_same(const Cloud& ours, const Cloud& ref, float tol) {
  ASSERT_EQ(ours.size(), ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) {
    ASSERT_NEAR(ours.x[i], ref.x[i], tol) << "leaf " << i;
    ASSERT_NEAR(ours.y[i], ref.y[i], tol) << "leaf " << i;
    ASSERT_NEAR(ours.z[i], ref.z[i], tol) << "leaf " << i;
    ASSERT_NEAR(ours.intensity[i], ref.intensity[i], 1e-5f) << "leaf " << i;
  }
}

Cloud random_cloud(std::size_t n, float offset, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-20.0f, 20.0f);
  std::uniform_real_distribution<float> v(0.0f, 1.0f);
  std::uniform_int_distribution<int> grid(-50, 50);
  Cloud c;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % 5 == 0) {
      // Exactly on leaf faces (multiples of 0.4 in float, as a sensor could produce).
      c.push_back(offset + static_cast<float>(grid(rng)) * 0.4f,
                  static_cast<float>(grid(rng)) * 0.4f, static_cast<float>(grid(rng)) * 0.4f,
                  v(rng));
    } else {
      c.push_back(offset + u(rng), u(rng), u(rng) * 0.1f, v(rng));
    }
  }
  return c;
}

TEST(Voxelize, MatchesMapReferenceIncludingNegativeAndFaceCoordinates) {
  const Cloud in = random_cloud(50000, 0.0f, 1);
  Cloud out;
  voxelize(in, {}, out);
  const Cloud ref = reference_voxelize(in, 0.4f);
  EXPECT_GT(ref.size(), 10000u);
  expect_same(out, ref, 1e-5f);
}

// The same bits as the plain run reference for every kind of block: scan-like runs (voxelize's
// SSE2 path), and blocks it must leave to its point-by-point path (a NaN or inf in any field,
// leaves beyond 2^30 from the origin, or more than 2^20 leaves apart within a block), at sizes
// around the block length, with exact zeros and points on leaf faces.
TEST(Voxelize, MatchesTheRunReferenceBitForBit) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::uniform_int_distribution<int> face(-40, 40);
  // A scan-like sweep: consecutive points 1-20 cm apart, so runs of several points.
  const auto sweep = [&](std::size_t n, float offset) {
    Cloud c;
    float angle = 0.0f;
    for (std::size_t p = 0; p < n; ++p) {
      angle += 0.002f + 0.02f * unit(rng);
      const float range = 5.0f + 30.0f * unit(rng) * unit(rng);
      c.push_back(offset + range * std::cos(angle), range * std::sin(angle),
                  -1.7f + 0.3f * unit(rng), unit(rng));
      if (p % 7 == 0) c.x.back() = static_cast<float>(face(rng)) * 0.4f;  // on a face
      if (p % 11 == 0) c.z.back() = 0.0f;
    }
    return c;
  };
  for (const std::size_t n : {1u, 2u, 255u, 256u, 257u, 511u, 4099u}) {
    for (const float leaf : {0.4f, 0.1f, 0.001f}) {
      const Cloud plain = sweep(n, 0.0f);
      Cloud out;
      voxelize(plain, {.leaf_size_m = leaf}, out);
      expect_bit_equal(out, reference_by_runs(plain, leaf),
                       "sweep n " + std::to_string(n) + " leaf " + std::to_string(leaf));

      Cloud broken = plain;  // every kind of point the SSE2 path refuses, spread over blocks
      for (std::size_t p = 3; p < n; p += 97) {
        switch ((p / 97) % 6) {
          case 0:
            broken.x[p] = nan;
            break;
          case 1:
            broken.y[p] = -inf;
            break;
          case 2:
            broken.intensity[p] = inf;
            break;
          case 3:
            broken.intensity[p] = nan;
            break;
          case 4:
            broken.x[p] = 3.0e6f;
            break;  // beyond 2^30 leaves of 1 mm
          default:
            broken.y[p] = -2.0e3f;
            break;  // beyond 2^20 leaves of 1 mm from the others
        }
      }
      voxelize(broken, {.leaf_size_m = leaf}, out);
      expect_bit_equal(out, reference_by_runs(broken, leaf),
                       "broken n " + std::to_string(n) + " leaf " + std::to_string(leaf));
    }
  }
  // A block whose first point is far (beyond 2^30 leaves) and the rest near, and the reverse.
  Cloud far = sweep(600, 0.0f);
  far.x[0] = 2.0e6f;
  far.x[300] = -2.0e6f;
  Cloud out;
  voxelize(far, {.leaf_size_m = 0.001f}, out);
  expect_bit_equal(out, reference_by_runs(far, 0.001f), "far first points");
}

TEST(Voxelize, PointsOnALeafFaceBelongToTheUpperLeaf) {
  Cloud in;
  in.push_back(1.0f, 0.0f, 0.0f, 1.0f);      // leaf x = 2 of 0.5 m leaves
  in.push_back(0.999f, 0.0f, 0.0f, 3.0f);    // leaf x = 1
  in.push_back(-0.5f, 0.0f, 0.0f, 5.0f);     // leaf x = -1 ([-0.5, 0))
  in.push_back(-0.25f, 0.0f, 0.0f, 7.0f);    // leaf x = -1
  in.push_back(-0.5001f, 0.0f, 0.0f, 9.0f);  // leaf x = -2
  Cloud out;
  voxelize(in, {.leaf_size_m = 0.5f}, out);
  ASSERT_EQ(out.size(), 4u);
  // Sorted by leaf: x = -2, -1, 1, 2.
  EXPECT_FLOAT_EQ(out.x[0], -0.5001f);
  EXPECT_FLOAT_EQ(out.x[1], -0.375f);
  EXPECT_FLOAT_EQ(out.intensity[1], 6.0f);
  EXPECT_FLOAT_EQ(out.x[2], 0.999f);
  EXPECT_FLOAT_EQ(out.x[3], 1.0f);
}

// Every float within 3 ulps of a leaf face, for faces up to ~1e11 leaves out, lands where
// floor(v / leaf) puts it. For the last two leaf sizes a product with 1 / leaf (instead of the
// division) puts v = 2^n * leaf one leaf low.
TEST(Voxelize, FloatsNextToLeafFacesMatchTheDivision) {
  for (const float leaf : {0.4f, 0.05f, 0.3f, 1.7f, 0.1f, 9.99041462f, 1.47609127f}) {
    Cloud in;
    for (const double scale : {1.0, 1024.0, 1.0e6, 3.0e8}) {
      for (int k = -300; k <= 300; ++k) {
        const float face = static_cast<float>(static_cast<double>(k) * scale * leaf);
        float v = face;
        for (int step = 0; step < 3; ++step) v = std::nextafter(v, -INFINITY);
        for (int step = 0; step < 7; ++step, v = std::nextafter(v, INFINITY)) {
          in.push_back(v, 0.0f, 0.0f, static_cast<float>(step));
        }
      }
    }
    Cloud out;
    voxelize(in, {.leaf_size_m = leaf}, out);
    const Cloud ref = reference_voxelize(in, leaf);
    ASSERT_EQ(out.size(), ref.size()) << "leaf " << leaf;
    for (std::size_t i = 0; i < ref.size(); ++i) {
      // Same members -> the same double sums in the same order -> the same bits.
      ASSERT_EQ(out.x[i], ref.x[i]) << "leaf " << leaf << ", voxel " << i;
      ASSERT_EQ(out.intensity[i], ref.intensity[i]) << "leaf " << leaf << ", voxel " << i;
    }
  }
}

TEST(Voxelize, OrderIsZMajorThenYThenX) {
  Cloud in;
  in.push_back(0.1f, 0.1f, 1.1f, 0.0f);  // (0, 0, 1)
  in.push_back(1.1f, 0.1f, 0.1f, 0.0f);  // (1, 0, 0)
  in.push_back(0.1f, 1.1f, 0.1f, 0.0f);  // (0, 1, 0)
  in.push_back(0.1f, 0.1f, 0.1f, 0.0f);  // (0, 0, 0)
  Cloud out;
  voxelize(in, {.leaf_size_m = 1.0f}, out);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_FLOAT_EQ(out.x[0], 0.1f);
  EXPECT_FLOAT_EQ(out.x[1], 1.1f);
  EXPECT_FLOAT_EQ(out.y[2], 1.1f);
  EXPECT_FLOAT_EQ(out.z[3], 1.1f);
}

TEST(Voxelize, FarFromTheOriginMatchesReference) {
  // 100 km east: float spacing there is 7.8 mm, keys must still be exact.
  const Cloud in = random_cloud(20000, 1.0e5f, 2);
  Cloud out;
  voxelize(in, {}, out);
  expect_same(out, reference_voxelize(in, 0.4f), 0.02f);
}

TEST(Voxelize, LeafCoordinatesBeyondTwoToTheThirtyMatchReference) {
  // With 1 mm leaves, points 2000 km out have leaf coordinates beyond 2^30, which voxelize takes
  // through its 64-bit path; they are mixed with near points (its 32-bit path) in every block
  // and run, with a NaN in between (z in one leaf: the box of 2e9 x 3e9 leaves fits 64 bits).
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-5.0f, 5.0f);
  Cloud in;
  for (int i = 0; i < 3000; ++i) {
    if (i % 3 == 0) {
      in.push_back(2.0e6f + u(rng), -3.0e6f + u(rng), 0.0005f, 1.0f);
    } else {
      in.push_back(u(rng) * 1e-3f, u(rng) * 1e-3f, 0.0005f, 2.0f);
    }
    if (i % 997 == 0) in.push_back(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f, 0.0f);
  }
  Cloud out;
  voxelize(in, {.leaf_size_m = 1e-3f}, out);
  expect_same(out, reference_voxelize(in, 1e-3f), 0.3f);  // float spacing at 3e6 m is 0.25 m
}

TEST(Voxelize, NonFinitePointsAreSkipped) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  Cloud in;
  in.push_back(0.1f, 0.1f, 0.1f, 2.0f);
  in.push_back(nan, 0.1f, 0.1f, 100.0f);
  in.push_back(0.2f, inf, 0.1f, 100.0f);
  in.push_back(0.2f, 0.1f, -inf, 100.0f);
  in.push_back(0.3f, 0.1f, 0.1f, nan);
  in.push_back(0.3f, 0.3f, 0.1f, 4.0f);
  Cloud out;
  voxelize(in, {}, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FLOAT_EQ(out.intensity[0], 3.0f);
  EXPECT_FLOAT_EQ(out.x[0], 0.2f);

  Cloud only_nan;
  only_nan.push_back(nan, nan, nan, nan);
  voxelize(only_nan, {}, out);
  EXPECT_TRUE(out.empty());
}

TEST(Voxelize, EmptyAndOnePoint) {
  Cloud in, out;
  out.push_back(1, 2, 3, 4);
  voxelize(in, {}, out);
  EXPECT_TRUE(out.empty());
  in.push_back(-7.3f, 2.5f, 0.01f, 0.5f);
  voxelize(in, {}, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out.x[0], -7.3f);
  EXPECT_EQ(out.intensity[0], 0.5f);
}

TEST(Voxelize, BadInputThrows) {
  Cloud in, out;
  in.push_back(0, 0, 0, 0);
  EXPECT_THROW(voxelize(in, {.leaf_size_m = 0.0f}, out), std::invalid_argument);
  EXPECT_THROW(voxelize(in, {.leaf_size_m = -1.0f}, out), std::invalid_argument);
  EXPECT_THROW(voxelize(in, {.leaf_size_m = std::numeric_limits<float>::quiet_NaN()}, out),
               std::invalid_argument);
  EXPECT_THROW(voxelize(in, {}, in), std::invalid_argument);
  Cloud huge;
  huge.push_back(3.0e38f, 0, 0, 0);
  huge.push_back(-3.0e38f, 0, 0, 0);
  EXPECT_THROW(voxelize(huge, {.leaf_size_m = 1e-20f}, out), std::invalid_argument);
  Cloud ragged = in;
  ragged.intensity.clear();
  EXPECT_THROW(voxelize(ragged, {}, out), std::invalid_argument);
}

TEST(Voxelize, InputOrderDoesNotChangeTheResult) {
  Cloud in = random_cloud(5000, 0.0f, 3);
  Cloud a, b;
  voxelize(in, {}, a);
  std::vector<std::size_t> perm(in.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(4));
  Cloud shuffled;
  for (std::size_t p : perm) shuffled.push_back(in.x[p], in.y[p], in.z[p], in.intensity[p]);
  voxelize(shuffled, {}, b);
  expect_same(b, a, 1e-6f);
}

TEST(Voxelize, ScratchOverloadDoesNotAllocateOnRepeat) {
  const Cloud in = random_cloud(20000, 0.0f, 5);
  VoxelGridScratch scratch;
  Cloud out;
  voxelize(in, {}, out, scratch);  // warms the scratch and the output capacity
  const uint64_t before = g_allocations.load();
  voxelize(in, {}, out, scratch);
  EXPECT_EQ(g_allocations.load() - before, 0u);
  expect_same(out, reference_voxelize(in, 0.4f), 1e-5f);
}

// A reserved scratch makes the first call as allocation-free as a repeat, for any cloud up to
// the reserved size, and changes no output bit.
TEST(Voxelize, ReservedScratchDoesNotAllocateOnTheFirstCall) {
  const Cloud in = random_cloud(20000, 0.0f, 6);
  VoxelGridScratch reserved;
  reserved.reserve(in.size());
  Cloud out;
  out.reserve(in.size());
  const uint64_t before = g_allocations.load();
  voxelize(in, {}, out, reserved);
  EXPECT_EQ(g_allocations.load() - before, 0u);
  Cloud grown;
  voxelize(in, {}, grown);
  ASSERT_EQ(out.size(), grown.size());
  EXPECT_EQ(out.x, grown.x);
  EXPECT_EQ(out.y, grown.y);
  EXPECT_EQ(out.z, grown.z);
  EXPECT_EQ(out.intensity, grown.intensity);
}

}  // namespace
}  // namespace ishot::localizer
