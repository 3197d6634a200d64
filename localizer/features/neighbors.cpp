#include "localizer/features/neighbors.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <nanoflann.hpp>

namespace ishot::localizer {
namespace {

// nanoflann's dataset interface over the Cloud's arrays, read in place.
struct CloudAdaptor {
  const Cloud* cloud;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return cloud->size(); }
  [[nodiscard]] float kdtree_get_pt(std::size_t i, std::size_t dim) const {
    return dim == 0 ? cloud->x[i] : (dim == 1 ? cloud->y[i] : cloud->z[i]);
  }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox& /*bb*/) const {
    return false;  // let nanoflann compute it
  }
};

using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>,
                                        CloudAdaptor, 3, uint32_t>;

}  // namespace

// nanoflann builds the tree; radius() walks it itself over a copy of the points in the tree's
// leaf order (nanoflann reads each point through its index: three scattered loads per point, the
// largest cost of a radius query). The walk takes the same branches in the same order with the
// same float arithmetic as nanoflann's searchLevel, so it returns the same neighbours in the same
// order: every feature built on it stays bit-identical.
struct NeighborSearch::Tree {
  CloudAdaptor adaptor;
  KdTree index;
  std::vector<float> x, y, z;  // x[k] = cloud.x[index.vAcc[k]]

  // nanoflann's constructor builds the tree (a buildIndex() here built it a second time: half of
  // the build cost, 1.2 ms of 2.5 on a KITTI scan's 11 k voxels).
  Tree(const Cloud& cloud, std::size_t leaf_size)
      : adaptor{&cloud}, index(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size)) {
    const std::size_t n = index.vAcc.size();
    x.resize(n);
    y.resize(n);
    z.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      const uint32_t i = index.vAcc[k];
      x[k] = cloud.x[i];
      y[k] = cloud.y[i];
      z[k] = cloud.z[i];
    }
  }

  using Node = KdTree::Node;

  // The squared distance from q to the point at leaf position k, as nanoflann's
  // L2_Simple_Adaptor computes it: ((0 + dx^2) + dy^2) + dz^2.
  [[nodiscard]] float dist2(const float (&q)[3], std::size_t k) const {
    const float dx = q[0] - x[k], dy = q[1] - y[k], dz = q[2] - z[k];
    float d2 = dx * dx;
    d2 += dy * dy;
    d2 += dz * dz;
    return d2;
  }

  // A query is a struct with the point q[3], bound() (squared distances below it are visited),
  // visit(k, d2) and kShrinks (visit may lower the bound: it is then read again per point).
  // RadiusQuery and NearestQuery below.

  // Visits the points k in [begin, end), in k order, whose squared distance is below the bound.
  // Four points at a time where SSE2 is there: the same IEEE operations as dist2, so the same
  // bits.
  template <class Query>
  void scan_leaf(Query& w, std::size_t begin, std::size_t end) const {
    std::size_t k = begin;
#if defined(__SSE2__)
    const __m128 vx = _mm_set1_ps(w.q[0]), vy = _mm_set1_ps(w.q[1]), vz = _mm_set1_ps(w.q[2]);
    for (; k + 4 <= end; k += 4) {
      const __m128 dx = _mm_sub_ps(vx, _mm_loadu_ps(x.data() + k));
      const __m128 dy = _mm_sub_ps(vy, _mm_loadu_ps(y.data() + k));
      const __m128 dz = _mm_sub_ps(vz, _mm_loadu_ps(z.data() + k));
      const __m128 d2 =
          _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      int mask = _mm_movemask_ps(_mm_cmplt_ps(d2, _mm_set1_ps(w.bound())));
      if (mask == 0) continue;
      alignas(16) float lanes[4];
      _mm_store_ps(lanes, d2);
      for (; mask != 0; mask &= mask - 1) {
        const int lane = __builtin_ctz(static_cast<unsigned>(mask));
        if (!Query::kShrinks || lanes[lane] < w.bound()) {
          w.visit(k + static_cast<std::size_t>(lane), lanes[lane]);
        }
      }
    }
#endif
    for (; k < end; ++k) {
      const float d2 = dist2(w.q, k);
      if (d2 < w.bound()) w.visit(k, d2);
    }
  }

  // Depth first, nearer child first; the farther child only when its box can hold a point below
  // the bound. dists[d] is the squared distance from the query to the node's box along axis d
  // and mindist2 their sum (nanoflann's incremental bound, with the same rounding).
  template <class Query>
  void walk(Query& w, const Node* node, float mindist2, float (&dists)[3]) const {
    if (node->child1 == nullptr && node->child2 == nullptr) {
      scan_leaf(w, node->node_type.lr.left, node->node_type.lr.right);
      return;
    }
    const int axis = node->node_type.sub.divfeat;
    const float value = w.q[axis];
    const float diff_low = value - node->node_type.sub.divlow;
    const float diff_high = value - node->node_type.sub.divhigh;
    const bool low_first = diff_low + diff_high < 0.0f;
    const float cut = low_first ? diff_high * diff_high : diff_low * diff_low;
    walk(w, low_first ? node->child1 : node->child2, mindist2, dists);
    const float saved = dists[axis];
    mindist2 = mindist2 + cut - saved;
    dists[axis] = cut;
    if (mindist2 <= w.bound()) walk(w, low_first ? node->child2 : node->child1, mindist2, dists);
    dists[axis] = saved;
  }

  // Squared distance from q to the root box, per axis and summed, as nanoflann's
  // computeInitialDistances.
  float root_distances(const float (&q)[3], float (&dists)[3]) const {
    float mindist2 = 0.0f;
    for (int d = 0; d < 3; ++d) {
      dists[d] = 0.0f;
      const auto& box = index.root_bbox[static_cast<std::size_t>(d)];
      if (q[d] < box.low) {
        dists[d] = (q[d] - box.low) * (q[d] - box.low);
        mindist2 += dists[d];
      }
      if (q[d] > box.high) {
        dists[d] = (q[d] - box.high) * (q[d] - box.high);
        mindist2 += dists[d];
      }
    }
    return mindist2;
  }
};

NeighborSearch::NeighborSearch(const Cloud& cloud, std::size_t leaf_size)
    : cloud_(&cloud), tree_(std::make_unique<Tree>(cloud, std::max<std::size_t>(leaf_size, 1))) {}
NeighborSearch::~NeighborSearch() = default;
NeighborSearch::NeighborSearch(NeighborSearch&&) noexcept = default;
NeighborSearch& NeighborSearch::operator=(NeighborSearch&&) noexcept = default;

namespace {

// Every point below the radius, appended in walk order.
struct RadiusQuery {
  static constexpr bool kShrinks = false;
  float q[3];
  float radius2;
  const uint32_t* ids;  // leaf position -> cloud index
  std::vector<Neighbor>* out;
  [[nodiscard]] float bound() const { return radius2; }
  void visit(std::size_t k, float d2) const { out->push_back({ids[k], d2}); }
};

// The nearest point below the bound, which shrinks to the nearest found so far: the first of
// the smallest distance in the walk's order is kept, as nanoflann's KNNResultSet keeps it for
// k = 1.
struct NearestQuery {
  static constexpr bool kShrinks = true;
  float q[3];
  float best2;
  std::size_t best = 0;
  bool found = false;
  [[nodiscard]] float bound() const { return best2; }
  void visit(std::size_t k, float d2) {
    best2 = d2;
    best = k;
    found = true;
  }
};

}  // namespace

std::size_t NeighborSearch::radius(const Eigen::Vector3f& query, float radius_m,
                                   std::vector<Neighbor>& out) const {
  out.clear();
  if (cloud_->empty()) return 0;
  RadiusQuery w{
      {query.x(), query.y(), query.z()}, radius_m * radius_m, tree_->index.vAcc.data(), &out};
  float dists[3];
  const float mindist2 = tree_->root_distances(w.q, dists);
  tree_->walk(w, tree_->index.root_node, mindist2, dists);
  return out.size();
}

bool NeighborSearch::nearest_within(const Eigen::Vector3f& query, float max_dist2_m2,
                                    Neighbor& out) const {
  if (cloud_->empty() || !(max_dist2_m2 >= 0.0f)) return false;
  // Just above the bound, so that a point exactly at it is found (d2 < best2).
  NearestQuery w{{query.x(), query.y(), query.z()},
                 std::nextafter(max_dist2_m2, std::numeric_limits<float>::infinity())};
  float dists[3];
  const float mindist2 = tree_->root_distances(w.q, dists);
  tree_->walk(w, tree_->index.root_node, mindist2, dists);
  if (!w.found) return false;
  out = {tree_->index.vAcc[w.best], w.best2};
  return true;
}

std::size_t NeighborSearch::nearest(const Eigen::Vector3f& query, std::size_t k,
                                    std::vector<Neighbor>& out) const {
  out.clear();
  k = std::min(k, cloud_->size());
  if (k == 0) return 0;
  out.resize(k);
  // KNNResultSet writes indices and distances into two arrays; reuse out's storage via a small
  // thread-local scratch so no allocation happens after the first query of a given k.
  thread_local std::vector<uint32_t> indices;
  thread_local std::vector<float> dists;
  indices.resize(k);
  dists.resize(k);
  nanoflann::KNNResultSet<float, uint32_t, std::size_t> result(k);
  result.init(indices.data(), dists.data());
  tree_->index.findNeighbors(result, query.data(), nanoflann::SearchParams());
  const std::size_t found = result.size();
  out.resize(found);
  for (std::size_t i = 0; i < found; ++i) out[i] = {indices[i], dists[i]};
  return found;
}

void check_keypoint_inputs(std::string_view who, const Cloud& cloud, const NeighborSearch& search,
                           std::span<const uint32_t> keypoints) {
  const std::string prefix = std::string(who) + ": ";
  if (&search.cloud() != &cloud) {
    throw std::invalid_argument(prefix + "the neighbour search must be built over this cloud");
  }
  for (const uint32_t k : keypoints) {
    if (k >= cloud.size()) {
      throw std::invalid_argument(prefix + "keypoint index " + std::to_string(k) +
                                  " is outside the cloud of " + std::to_string(cloud.size()) +
                                  " points");
    }
  }
}

}  // namespace ishot::localizer
