#include "localizer/places/place_cut.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace ishot::localizer {
namespace {

// Voxel indices are packed 21 bits per axis: +-2^20 leaves = +-419 km at 0.4 m.
constexpr int64_t kKeyOffset = int64_t{1} << 20;
constexpr int64_t kKeyMask = (int64_t{1} << 21) - 1;

struct VoxelSums {
  double x = 0.0, y = 0.0, z = 0.0;  // double: world coordinates of 1e3 m summed 1e4 times
  double raw = 0.0, calibrated = 0.0;
  uint32_t count = 0;
};

// Open addressing with linear probing: one flat array of keys and one of slots, no node per
// voxel (std::unordered_map costs an allocation and ~40 bytes per voxel). Packed keys use 63
// bits, so all ones marks an empty cell.
class VoxelIndex {
 public:
  static constexpr uint64_t kEmpty = ~uint64_t{0};

  // The slot of `key`, or `next_slot` after inserting it (then *inserted = true).
  uint32_t find_or_insert(uint64_t key, uint32_t next_slot, bool* inserted) {
    if (2 * (size_ + 1) > keys_.size()) grow();
    std::size_t cell = home(key);
    while (keys_[cell] != kEmpty) {
      if (keys_[cell] == key) {
        *inserted = false;
        return slots_[cell];
      }
      cell = (cell + 1) & (keys_.size() - 1);
    }
    keys_[cell] = key;
    slots_[cell] = next_slot;
    ++size_;
    *inserted = true;
    return next_slot;
  }
  // (key, slot) of every voxel, in no particular order.
  template <class Fn>
  void for_each(Fn&& fn) const {
    for (std::size_t c = 0; c < keys_.size(); ++c) {
      if (keys_[c] != kEmpty) fn(keys_[c], slots_[c]);
    }
  }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  void release() {
    std::vector<uint64_t>().swap(keys_);
    std::vector<uint32_t>().swap(slots_);
    size_ = 0;
  }

 private:
  [[nodiscard]] std::size_t home(uint64_t key) const noexcept {
    // Fibonacci hashing: the top bits of key * 2^64 / phi.
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
  }
  void grow() {
    const std::size_t cells = keys_.empty() ? 1024 : 2 * keys_.size();
    std::vector<uint64_t> old_keys(cells, kEmpty);
    std::vector<uint32_t> old_slots(cells);
    old_keys.swap(keys_);  // keys_ is now the larger, empty table
    old_slots.swap(slots_);
    shift_ = 64 - std::countr_zero(cells);
    for (std::size_t c = 0; c < old_keys.size(); ++c) {
      if (old_keys[c] == kEmpty) continue;
      std::size_t cell = home(old_keys[c]);
      while (keys_[cell] != kEmpty) cell = (cell + 1) & (cells - 1);
      keys_[cell] = old_keys[c];
      slots_[cell] = old_slots[c];
    }
  }

  std::vector<uint64_t> keys_;  // power-of-two size, load <= 1/2
  std::vector<uint32_t> slots_;
  std::size_t size_ = 0;
  int shift_ = 64;
};

struct OpenPlace {
  Place place;  // id, centre and pose from the start; cloud filled when compacted
  bool compacted = false;
  VoxelIndex index;
  std::vector<VoxelSums> sums;
};

Eigen::Isometry3d interpolate(const StampedPose& a, const StampedPose& b, double f) {
  const Eigen::Quaterniond qa(a.T_world_base.rotation());
  const Eigen::Quaterniond qb(b.T_world_base.rotation());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = qa.slerp(f, qb).toRotationMatrix();
  T.translation() = (1.0 - f) * a.T_world_base.translation() + f * b.T_world_base.translation();
  return T;
}

void compact(OpenPlace& open) {
  std::vector<std::pair<uint64_t, uint32_t>> order;
  order.reserve(open.index.size());
  open.index.for_each([&order](uint64_t key, uint32_t slot) { order.emplace_back(key, slot); });
  // Sorted by packed key = by (ix, iy, iz): the output order does not depend on hashing or on
  // the order in which voxels were first seen.
  std::sort(order.begin(), order.end());
  Place& place = open.place;
  place.cloud.resize(order.size());
  place.intensity_calibrated.resize(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    const VoxelSums& s = open.sums[order[i].second];
    const double n = s.count;
    place.cloud.x[i] = static_cast<float>(s.x / n);
    place.cloud.y[i] = static_cast<float>(s.y / n);
    place.cloud.z[i] = static_cast<float>(s.z / n);
    place.cloud.intensity[i] = static_cast<float>(s.raw / n);
    place.intensity_calibrated[i] = static_cast<float>(s.calibrated / n);
  }
  open.index.release();
  std::vector<VoxelSums>().swap(open.sums);
  open.compacted = true;
}

}  // namespace

struct PlaceCutter::State {
  PlaceCutConfig config;
  std::vector<StampedPose> trajectory;
  std::vector<OpenPlace> places;
  std::vector<int64_t> center_t_ns;  // parallel to places, non-decreasing
  int64_t horizon_ns = std::numeric_limits<int64_t>::min();
  PlaceCutStats stats;

  // Sensor position at t (t within the trajectory), linear between the bracketing poses.
  [[nodiscard]] Eigen::Vector3d position_at(int64_t t) const {
    const auto it =
        std::upper_bound(trajectory.begin(), trajectory.end(), t,
                         [](int64_t value, const StampedPose& p) { return value < p.t_ns; });
    if (it == trajectory.end()) return trajectory.back().T_world_base.translation();
    const StampedPose& b = *it;
    const StampedPose& a = *(it - 1);  // it != begin: t >= first time
    const double f = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    return (1.0 - f) * a.T_world_base.translation() + f * b.T_world_base.translation();
  }
};

PlaceCutter::PlaceCutter(std::vector<StampedPose> trajectory, const PlaceCutConfig& config)
    : state_(std::make_unique<State>()) {
  if (trajectory.empty()) throw PlaceCutError("PlaceCutter: the trajectory is empty");
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    if (trajectory[i].t_ns <= trajectory[i - 1].t_ns) {
      throw PlaceCutError("PlaceCutter: trajectory times must increase; pose " + std::to_string(i) +
                          " has t_ns " + std::to_string(trajectory[i].t_ns) + " after " +
                          std::to_string(trajectory[i - 1].t_ns));
    }
  }
  if (!(config.spacing_m > 0.0f) || !(config.leaf_size_m > 0.0f) || config.half_window_ns < 0) {
    throw PlaceCutError(
        "PlaceCutter: spacing_m and leaf_size_m must be > 0 and half_window_ns >= 0");
  }
  State& s = *state_;
  s.config = config;
  s.trajectory = std::move(trajectory);
  const auto& poses = s.trajectory;

  // Centre k at travelled distance k * spacing, interpolated inside the segment that reaches it.
  auto add_center = [&s](int64_t t, const Eigen::Isometry3d& T) {
    OpenPlace open;
    open.place.id = static_cast<uint32_t>(s.places.size());
    open.place.center_t_ns = t;
    open.place.T_world_base = T;
    s.places.push_back(std::move(open));
    s.center_t_ns.push_back(t);
  };
  add_center(poses.front().t_ns, poses.front().T_world_base);
  const double spacing = config.spacing_m;
  double travelled = 0.0;
  double next = spacing;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const double step =
        (poses[i].T_world_base.translation() - poses[i - 1].T_world_base.translation()).norm();
    while (step > 0.0 && travelled + step >= next) {
      const double f = (next - travelled) / step;
      const auto dt = static_cast<double>(poses[i].t_ns - poses[i - 1].t_ns);
      add_center(poses[i - 1].t_ns + static_cast<int64_t>(std::llround(f * dt)),
                 interpolate(poses[i - 1], poses[i], f));
      next += spacing;
    }
    travelled += step;
  }
}

PlaceCutter::~PlaceCutter() = default;
PlaceCutter::PlaceCutter(PlaceCutter&&) noexcept = default;
PlaceCutter& PlaceCutter::operator=(PlaceCutter&&) noexcept = default;

void PlaceCutter::add(const PointChunk& chunk) {
  const std::size_t n = chunk.x.size();
  if (chunk.y.size() != n || chunk.z.size() != n || chunk.intensity_raw.size() != n ||
      chunk.intensity_calibrated.size() != n || chunk.t_ns.size() != n) {
    throw PlaceCutError("PlaceCutter::add: x, y, z, intensities and t_ns differ in length");
  }
  State& s = *state_;
  const PlaceCutConfig& c = s.config;
  const int64_t t_first = s.trajectory.front().t_ns;
  const int64_t t_last = s.trajectory.back().t_ns;
  const double max_range2 =
      c.max_range_m > 0.0f ? static_cast<double>(c.max_range_m) * c.max_range_m : -1.0;
  const double inv_leaf = 1.0 / static_cast<double>(c.leaf_size_m);
  s.stats.points += n;
  for (std::size_t i = 0; i < n; ++i) {
    const int64_t t = chunk.t_ns[i];
    const Eigen::Vector3d p(chunk.x[i], chunk.y[i], chunk.z[i]);
    if (t < t_first || t > t_last) {
      ++s.stats.outside_trajectory;
      continue;
    }
    if (t < s.horizon_ns) {
      ++s.stats.late;
      continue;
    }
    const Eigen::Vector3d cell = (p * inv_leaf).array().floor();
    if (!cell.allFinite() || cell.cwiseAbs().maxCoeff() >= static_cast<double>(kKeyOffset)) {
      ++s.stats.non_finite;
      continue;
    }
    if (max_range2 > 0.0 && (p - s.position_at(t)).squaredNorm() > max_range2) {
      ++s.stats.out_of_range;
      continue;
    }
    // Places whose window holds t: centres in [t - h, t + h], each visited once.
    auto first = std::lower_bound(s.center_t_ns.begin(), s.center_t_ns.end(), t - c.half_window_ns);
    std::size_t k = static_cast<std::size_t>(first - s.center_t_ns.begin());
    if (k == s.places.size() || s.center_t_ns[k] > t + c.half_window_ns) {
      ++s.stats.outside_windows;
      continue;
    }
    uint64_t key = 0;
    for (int axis = 0; axis < 3; ++axis) {
      key = (key << 21) |
            static_cast<uint64_t>((static_cast<int64_t>(cell[axis]) + kKeyOffset) & kKeyMask);
    }
    for (; k < s.places.size() && s.center_t_ns[k] <= t + c.half_window_ns; ++k) {
      OpenPlace& open = s.places[k];
      bool inserted = false;
      const uint32_t slot =
          open.index.find_or_insert(key, static_cast<uint32_t>(open.sums.size()), &inserted);
      if (inserted) open.sums.emplace_back();
      VoxelSums& v = open.sums[slot];
      v.x += p.x();
      v.y += p.y();
      v.z += p.z();
      v.raw += chunk.intensity_raw[i];
      v.calibrated += chunk.intensity_calibrated[i];
      ++v.count;
      ++s.stats.memberships;
    }
  }
}

void PlaceCutter::flush_until(int64_t t_ns) {
  State& s = *state_;
  s.horizon_ns = std::max(s.horizon_ns, t_ns);
  for (std::size_t k = 0; k < s.places.size(); ++k) {
    OpenPlace& open = s.places[k];
    // Window end before the horizon: no accepted point can reach it any more.
    if (!open.compacted && s.center_t_ns[k] + s.config.half_window_ns < s.horizon_ns) {
      compact(open);
    }
  }
}

std::vector<Place> PlaceCutter::finish() {
  State& s = *state_;
  std::vector<Place> out;
  out.reserve(s.places.size());
  for (OpenPlace& open : s.places) {
    if (!open.compacted) compact(open);
    out.push_back(std::move(open.place));
  }
  s.places.clear();
  s.center_t_ns.clear();
  return out;
}

std::size_t PlaceCutter::place_count() const noexcept { return state_->places.size(); }

const PlaceCutStats& PlaceCutter::stats() const noexcept { return state_->stats; }

}  // namespace ishot::localizer
