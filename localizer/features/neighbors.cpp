#include "localizer/features/neighbors.hpp"

#include <algorithm>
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
  struct Query {
    float q[3];
    float radius2;
    std::vector<Neighbor>* out;
  };

  // Appends the points k in [begin, end) within the radius, in k order. The distance is computed
  // as nanoflann's L2_Simple_Adaptor does, ((0 + dx^2) + dy^2) + dz^2, four points at a time
  // where SSE2 is there (the same IEEE operations, so the same bits).
  void scan_leaf(const Query& w, std::size_t begin, std::size_t end) const {
    const float *px = x.data(), *py = y.data(), *pz = z.data();
    const uint32_t* ids = index.vAcc.data();
    const float qx = w.q[0], qy = w.q[1], qz = w.q[2], radius2 = w.radius2;
    std::vector<Neighbor>& out = *w.out;
    std::size_t k = begin;
#if defined(__SSE2__)
    const __m128 vx = _mm_set1_ps(qx), vy = _mm_set1_ps(qy), vz = _mm_set1_ps(qz);
    const __m128 vr = _mm_set1_ps(radius2);
    for (; k + 4 <= end; k += 4) {
      const __m128 dx = _mm_sub_ps(vx, _mm_loadu_ps(px + k));
      const __m128 dy = _mm_sub_ps(vy, _mm_loadu_ps(py + k));
      const __m128 dz = _mm_sub_ps(vz, _mm_loadu_ps(pz + k));
      const __m128 d2 =
          _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      int mask = _mm_movemask_ps(_mm_cmplt_ps(d2, vr));
      if (mask == 0) continue;
      alignas(16) float dist2[4];
      _mm_store_ps(dist2, d2);
      for (; mask != 0; mask &= mask - 1) {
        const int lane = __builtin_ctz(static_cast<unsigned>(mask));
        out.push_back({ids[k + static_cast<std::size_t>(lane)], dist2[lane]});
      }
    }
#endif
    for (; k < end; ++k) {
      const float dx = qx - px[k], dy = qy - py[k], dz = qz - pz[k];
      float dist2 = dx * dx;
      dist2 += dy * dy;
      dist2 += dz * dz;
      if (dist2 < radius2) out.push_back({ids[k], dist2});
    }
  }

  // Depth first, nearer child first; the farther child only when its box can hold a point within
  // the radius. dists[d] is the squared distance from the query to the node's box along axis d and
  // mindist2 their sum (nanoflann's incremental bound, with the same rounding).
  void walk(const Query& w, const Node* node, float mindist2, float (&dists)[3]) const {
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
    if (mindist2 <= w.radius2) walk(w, low_first ? node->child2 : node->child1, mindist2, dists);
    dists[axis] = saved;
  }
};

NeighborSearch::NeighborSearch(const Cloud& cloud, std::size_t leaf_size)
    : cloud_(&cloud), tree_(std::make_unique<Tree>(cloud, std::max<std::size_t>(leaf_size, 1))) {}
NeighborSearch::~NeighborSearch() = default;
NeighborSearch::NeighborSearch(NeighborSearch&&) noexcept = default;
NeighborSearch& NeighborSearch::operator=(NeighborSearch&&) noexcept = default;

std::size_t NeighborSearch::radius(const Eigen::Vector3f& query, float radius_m,
                                   std::vector<Neighbor>& out) const {
  out.clear();
  if (cloud_->empty()) return 0;
  const Tree::Query walk{{query.x(), query.y(), query.z()}, radius_m * radius_m, &out};
  // Squared distance to the root box, as nanoflann's computeInitialDistances.
  float dists[3] = {0.0f, 0.0f, 0.0f};
  float mindist2 = 0.0f;
  for (int d = 0; d < 3; ++d) {
    const auto& box = tree_->index.root_bbox[static_cast<std::size_t>(d)];
    if (walk.q[d] < box.low) {
      dists[d] = (walk.q[d] - box.low) * (walk.q[d] - box.low);
      mindist2 += dists[d];
    }
    if (walk.q[d] > box.high) {
      dists[d] = (walk.q[d] - box.high) * (walk.q[d] - box.high);
      mindist2 += dists[d];
    }
  }
  tree_->walk(walk, tree_->index.root_node, mindist2, dists);
  return out.size();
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
