#pragma once
// Exact two-nearest-neighbour search (Euclidean) of query descriptor rows against a database of
// descriptor rows: the votes {place, tau} of the paper's Sec. III-C, tau = NNDR of eq. 4.
// Approximate distances ||q||^2 + ||d||^2 - 2 q.d over query x database tiles rank candidates,
// which are then recomputed exactly, so the result equals a plain double loop: distance = sqrt
// of the sequential double sum of squared differences; ties go to the lower row.
// The products q.d: tiles of <= 32 queries (a scan's batch) use a small-batch kernel that reads
// the database rows in place with FMA; it is compiled for AVX2+FMA only (function attributes)
// and chosen at run time when the CPU has both, so the binary stays baseline x86-64 and runs on
// any x86-64 (other architectures build without it). Otherwise (older CPU, larger tiles,
// allow_simd = false) Eigen's matrix product.
// The results are identical either way.
// Thread-safety: a DescriptorDatabase is read-only during match(); one Matcher serves one caller.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "localizer/features/descriptor.hpp"
#include "platform/worker_pool.hpp"

namespace ishot::localizer {

inline constexpr uint32_t kNoRow = std::numeric_limits<uint32_t>::max();

struct Match2 {
  uint32_t best = kNoRow, second = kNoRow;                   // database rows; kNoRow where missing
  float best_dist = std::numeric_limits<float>::infinity();  // Euclidean; +inf where missing
  float second_dist = std::numeric_limits<float>::infinity();  // >= best_dist
  [[nodiscard]] bool valid() const noexcept { return best != kNoRow; }
  // NNDR, paper eq. 4: best / second in [0, 1]; 1 when there is no second neighbour (no
  // evidence of distinctiveness) or both distances are 0.
  [[nodiscard]] float tau() const noexcept {
    return (second == kNoRow || second_dist <= 0.0f) ? 1.0f : best_dist / second_dist;
  }
};

// Where a database row came from, as the caller states it.
struct DatabaseEntry {
  uint32_t place_id = 0;
  uint32_t keypoint = 0;  // index into that place's keypoints / descriptor rows
};

// Descriptor rows in one contiguous row-major array: either owned (the ok rows of many
// DescriptorBlocks, in the order added; allocates while it grows) or a view over rows that
// outlive it (a memory-mapped place database: no copy). A view keeps every row; rows whose status
// is not kOk are excluded from matching (squared norm +inf: never a candidate, skipped by the
// exact fallback). Read-only (and thread-safe) once filled.
class DescriptorDatabase {
 public:
  explicit DescriptorDatabase(int dims);
  // The view: rows.size() == status.size() * dims == entries.size() * dims. Computes the squared
  // norms (4 bytes a row). Throws std::invalid_argument on mismatched sizes.
  DescriptorDatabase(int dims, std::span<const float> rows, std::span<const uint8_t> status,
                     std::vector<DatabaseEntry> entries);
  // Appends the rows of `block` whose status is kOk; entries[i] describes block row i. Throws
  // std::invalid_argument when dims or the entry count do not match, std::logic_error on a view.
  void add(const DescriptorBlock& block, std::span<const DatabaseEntry> entries);
  // Same, with entry {place_id, row index} for every block row.
  void add_place(const DescriptorBlock& block, uint32_t place_id);

  [[nodiscard]] std::size_t size() const noexcept { return entries_.size(); }
  [[nodiscard]] int dims() const noexcept { return dims_; }
  [[nodiscard]] const DatabaseEntry& entry(std::size_t row) const noexcept { return entries_[row]; }
  [[nodiscard]] std::span<const float> row(std::size_t row) const noexcept;
  [[nodiscard]] const float* data() const noexcept { return view_ ? view_ : values_.data(); }
  [[nodiscard]] bool excluded(std::size_t row) const noexcept { return !(norms2_[row] < kInf); }
  [[nodiscard]] std::span<const float> squared_norms() const noexcept { return norms2_; }
  [[nodiscard]] float max_squared_norm() const noexcept { return max_norm2_; }  // of the others

 private:
  static constexpr float kInf = std::numeric_limits<float>::infinity();
  int dims_;
  const float* view_ = nullptr;  // the viewed rows, or nullptr when owned
  std::vector<float> values_;    // owned: size() x dims, row-major
  std::vector<float> norms2_;    // ||row||^2 (computed in double); +inf = excluded
  float max_norm2_ = 0.0f;
  std::vector<DatabaseEntry> entries_;
};

struct MatcherConfig {
  int query_tile = 256;    // queries per matrix product (fewer when the pool would idle)
  int db_tile = 4096;      // database rows per matrix product
  int candidates = 8;      // approximate winners kept per query for the exact recompute (>= 2)
  bool allow_simd = true;  // small-batch kernel (AVX2+FMA) when the CPU has it; false: Eigen only
};

class Matcher {
 public:
  // Allocates the per-worker tile scratch for up to `workers` workers (query_tile x db_tile
  // floats each, 4 MiB at the defaults). Throws std::invalid_argument on a bad config.
  Matcher(const MatcherConfig& config, int workers);
  ~Matcher();
  Matcher(Matcher&&) noexcept;
  Matcher& operator=(Matcher&&) noexcept;

  // out[i] = the two nearest database rows of query row i; a query whose status is not kOk gets
  // Match2{} (invalid). A batch of <= query_tile queries is one tile and several workers split
  // the database (each streams its own ranges of rows once); larger batches go to the workers as
  // query tiles. The result does not depend on pool.size() nor on the kernel used.
  // Allocates only while `out` grows (Eigen's product may allocate its packing buffers once per
  // tile, never per query; the small-batch kernel never allocates). Throws std::invalid_argument
  // when dims differ or pool.size() exceeds the workers given at construction.
  void match(const DescriptorDatabase& db, const DescriptorBlock& queries,
             platform::WorkerPool& pool, std::vector<Match2>& out);

  // Queries of the last match() whose approximate candidates could not prove the exact answer
  // (many near-equal distances) and were searched again by the exact loop.
  [[nodiscard]] std::size_t last_exact_fallbacks() const noexcept { return fallbacks_; }

 private:
  struct Scratch;
  MatcherConfig config_;
  std::vector<Scratch> scratch_;  // one per worker
  bool use_kernel_;  // allow_simd and the CPU has AVX2+FMA (checked once, at construction)
  std::size_t fallbacks_ = 0;
};

}  // namespace ishot::localizer
