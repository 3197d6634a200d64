#pragma once
// 3D neighbour search over a Cloud's own x/y/z arrays (nanoflann k-d tree built through an
// adaptor; radius and bounded nearest queries read a copy of the coordinates in the tree's leaf
// order, 12 bytes a point). The cloud must outlive the index and not change while it exists.
// Queries are const and thread-safe; each thread passes its own result vector, which is cleared and
// refilled, so a query allocates only while that vector grows beyond its capacity.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "localizer/features/cloud.hpp"

namespace ishot::localizer {

struct Neighbor {
  uint32_t index = 0;     // into the cloud
  float dist2_m2 = 0.0f;  // squared distance to the query
};

class NeighborSearch {
 public:
  // Builds the tree (O(n log n)). `leaf_size`: points per leaf, 10-20 is fastest for radius search.
  explicit NeighborSearch(const Cloud& cloud, std::size_t leaf_size = 16);
  ~NeighborSearch();
  NeighborSearch(NeighborSearch&&) noexcept;
  NeighborSearch& operator=(NeighborSearch&&) noexcept;

  // All points with squared distance < radius_m^2, in no particular order. Returns out.size().
  std::size_t radius(const Eigen::Vector3f& query, float radius_m,
                     std::vector<Neighbor>& out) const;
  // The k nearest points, nearest first (fewer if the cloud is smaller). Returns out.size().
  std::size_t nearest(const Eigen::Vector3f& query, std::size_t k,
                      std::vector<Neighbor>& out) const;

  // The nearest point with squared distance <= max_dist2_m2, into `out`; false when there is
  // none. The same point as nearest(query, 1) whenever that one lies within the bound (ties
  // too: the tree is walked in the same order), but subtrees beyond the bound are never
  // entered, so a query far from every point costs little (ICP's outliers). No allocation.
  bool nearest_within(const Eigen::Vector3f& query, float max_dist2_m2, Neighbor& out) const;

  [[nodiscard]] const Cloud& cloud() const noexcept { return *cloud_; }

 private:
  struct Tree;
  const Cloud* cloud_;
  std::unique_ptr<Tree> tree_;
};

// The check every descriptor makes first: `search` indexes `cloud` itself and every keypoint is
// one of its points. Throws std::invalid_argument("<who>: ...") naming the offending index.
void check_keypoint_inputs(std::string_view who, const Cloud& cloud, const NeighborSearch& search,
                           std::span<const uint32_t> keypoints);

}  // namespace ishot::localizer
