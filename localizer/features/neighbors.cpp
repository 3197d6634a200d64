#include "localizer/features/neighbors.hpp"

#include <algorithm>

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

// Result set that appends into the caller's vector (nanoflann's own one wants pairs).
class RadiusInto {
 public:
  using DistanceType = float;
  using IndexType = uint32_t;
  RadiusInto(float radius2, std::vector<Neighbor>& out) : radius2_(radius2), out_(out) {}
  [[nodiscard]] std::size_t size() const { return out_.size(); }
  [[nodiscard]] bool full() const { return true; }
  bool addPoint(float dist2, uint32_t index) {
    if (dist2 < radius2_) out_.push_back({index, dist2});
    return true;
  }
  [[nodiscard]] float worstDist() const { return radius2_; }

 private:
  float radius2_;
  std::vector<Neighbor>& out_;
};

}  // namespace

struct NeighborSearch::Tree {
  CloudAdaptor adaptor;
  KdTree index;
  Tree(const Cloud& cloud, std::size_t leaf_size)
      : adaptor{&cloud}, index(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size)) {
    index.buildIndex();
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
  RadiusInto result(radius_m * radius_m, out);
  tree_->index.findNeighbors(result, query.data(), nanoflann::SearchParams(32, 0.0f, false));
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

}  // namespace ishot::localizer
