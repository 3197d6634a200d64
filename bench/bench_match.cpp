// The localizer's exact 2-NN matcher (localizer/match/matcher.hpp) at the paper's scale, side by
// side with a plain brute-force loop and, when installed, FAISS IndexFlatL2 (exact) and hnswlib
// HierarchicalNSW (approximate), on the same data and thread count. The paper's bottleneck is this
// search: 2.9 s per scan with libnabo (Sec. IV-B), over a database of 154,800 ISHOT rows x 1344
// dims, 832 MB in fp32 — so one batch of queries cannot be faster than one pass of the memory
// bus over the database. That floor is measured in the same run (a vectorised sum of every float
// of the database on the same threads), and each method's time is given as a ratio to it.
//
// Data: synthetic and seeded. Rows are shaped like ISHOT rows: non-negative histogram-like values
// (32 volumes x 11 shape bins, then 32 volumes x 31 intensity bins, sparse), each half unit-L2
// and weighted sqrt(0.5) (the paper's eq. 3 weighting at 0.5), so the whole row is unit-L2.
// Queries are noisy copies of database rows (noise scale drawn per query), so every query has a
// true neighbour and tau = d1/d2 (eq. 4) spreads over (0, 1).
//
// Timing: each repeat runs every batch of every method in turn (so all methods see the same
// machine load); a method's time is its best batch over all repeats (the machine is shared and
// noisy) and the median next to it. The plain loop runs one repeat (it is ~100x slower). The row
// "queries split per worker" is our matcher forced onto its many-query path (one query tile per
// worker, each streaming the whole database), to show what splitting the database gains. The
// row "Eigen product" is our matcher with allow_simd = false: Eigen's matrix product instead of
// the small-batch AVX2+FMA kernel (what match() used for every batch before that kernel).
// Checks: ours must equal the plain loop (best and second rows) on every query of the bench, and
// the Eigen-product row bit for bit (rows and distances);
// recall@2 and the share of queries whose tau equals ours (within 1e-6) for the others.
//
// Usage: bench_match [--rows N] [--queries-per-batch N] [--batches N] [--threads N]
//                    [--repeats N] [--large-batch N] [--seed N] [--skip plain,faiss,hnsw,large]
//                    [--quick]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <queue>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "localizer/features/descriptor.hpp"
#include "localizer/match/matcher.hpp"
#include "platform/statistics.hpp"
#include "platform/thread.hpp"
#include "platform/worker_pool.hpp"

#ifdef ISHOT_HAVE_FAISS
#include <faiss/IndexFlat.h>
#include <omp.h>
#endif
#ifdef ISHOT_HAVE_HNSWLIB
#include <hnswlib/hnswlib.h>
#endif

namespace {

using namespace ishot;
using localizer::DescriptorBlock;
using localizer::DescriptorDatabase;
using localizer::kNoRow;
using localizer::Match2;

constexpr int kShapeDims = localizer::kShotDims;  // 352: the SHOT half (32 volumes x 11 bins)
constexpr int kDims = localizer::kIshotDims;      // 1344 = 352 + 32 volumes x 31 intensity bins
constexpr double kTauTolerance = 1e-6;

struct Options {
  std::size_t rows = 154'800;  // the paper's database (Sec. IV-B)
  std::size_t queries_per_batch = 16;
  int batches = 4;
  int threads = 2;
  int repeats = 5;
  std::size_t large_batch = 256;  // the compute-bound regime, ours and FAISS only
  uint64_t seed = 6;
  std::vector<std::string> skip;  // from a comma-separated list: plain, faiss, hnsw, large
  [[nodiscard]] bool skipped(const char* what) const {
    return std::find(skip.begin(), skip.end(), what) != skip.end();
  }
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--rows")
      o.rows = std::stoul(value());
    else if (a == "--queries-per-batch")
      o.queries_per_batch = std::stoul(value());
    else if (a == "--batches")
      o.batches = std::stoi(value());
    else if (a == "--threads")
      o.threads = std::stoi(value());
    else if (a == "--repeats")
      o.repeats = std::stoi(value());
    else if (a == "--large-batch")
      o.large_batch = std::stoul(value());
    else if (a == "--seed")
      o.seed = std::stoull(value());
    else if (a == "--skip") {
      std::stringstream list(value());
      for (std::string item; std::getline(list, item, ',');) o.skip.push_back(item);
    } else if (a == "--quick")
      o.rows = 8'000, o.batches = 2, o.repeats = 2, o.large_batch = 64;
    else
      throw std::invalid_argument("unknown option " + a + " (see the header of bench_match.cpp)");
  }
  if (o.rows < 3 || o.queries_per_batch < 1 || o.batches < 1 || o.threads < 1 || o.repeats < 1)
    throw std::invalid_argument(
        "--rows >= 3, --queries-per-batch, --batches, --threads, "
        "--repeats >= 1");
  return o;
}

// ---- deterministic data ------------------------------------------------------------------------

// SplitMix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014):
// one independent stream per (seed, row), so rows can be made in parallel and stay the same.
struct Rng {
  uint64_t state;
  Rng(uint64_t seed, uint64_t stream, uint64_t index)
      : state(seed * 0x9E3779B97F4A7C15ull ^ stream * 0xBF58476D1CE4E5B9ull ^
              index * 0x94D049BB133111EBull) {
    next();
  }
  uint64_t next() noexcept {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  float uniform() noexcept { return static_cast<float>(next() >> 40) * 0x1.0p-24f; }
};

// Scales [begin, end) to L2 norm `norm` (a bin set to 1 first if the part is all zero).
void normalise(float* v, int begin, int end, double norm) {
  double n2 = 0.0;
  for (int k = begin; k < end; ++k) n2 += static_cast<double>(v[k]) * v[k];
  if (n2 == 0.0) v[begin] = 1.0f, n2 = 1.0;
  const auto s = static_cast<float>(norm / std::sqrt(n2));
  for (int k = begin; k < end; ++k) v[k] *= s;
}

void normalise_halves(float* v) {
  const double half = std::sqrt(0.5);
  normalise(v, 0, kShapeDims, half);
  normalise(v, kShapeDims, kDims, half);
}

// A histogram-like ISHOT row: per volume a weight (a fifth of the volumes empty), a third of its
// bins filled.
void make_row(uint64_t seed, uint64_t stream, uint64_t index, float* v) {
  Rng rng(seed, stream, index);
  auto fill = [&](int begin, int volumes, int bins) {
    for (int vol = 0; vol < volumes; ++vol) {
      const float weight = rng.uniform() < 0.2f ? 0.0f : rng.uniform();
      for (int b = 0; b < bins; ++b) {
        const float u = rng.uniform();
        v[begin + vol * bins + b] = u < 0.35f ? weight * rng.uniform() : 0.0f;
      }
    }
  };
  fill(0, 32, 11);
  fill(kShapeDims, 32, 31);
  normalise_halves(v);
}

// Query q of a batch: database row `source` plus a histogram-like noise row of scale s, with s
// drawn per query in [0.1, 3] so that tau spreads from clear to ambiguous matches.
void make_query(uint64_t seed, uint64_t query, std::size_t rows, const DescriptorDatabase& db,
                float* v, uint32_t* source) {
  Rng rng(seed, 2, query);
  *source = static_cast<uint32_t>(rng.next() % rows);
  const float scale = 0.1f + 2.9f * rng.uniform();
  make_row(seed, 3, query, v);
  const auto row = db.row(*source);
  for (int k = 0; k < kDims; ++k) v[k] = row[static_cast<std::size_t>(k)] + scale * v[k];
  normalise_halves(v);
}

// ---- memory ------------------------------------------------------------------------------------

struct Memory {
  double rss_mb = 0, hwm_mb = 0;
};

Memory memory() {
  Memory m;
  std::ifstream status("/proc/self/status");
  std::string key;
  while (status >> key) {
    double kb = 0;
    // kB of 1024 bytes; MB here are 10^6 bytes, as in "832 MB".
    if (key == "VmRSS:" && status >> kb)
      m.rss_mb = kb * 1024.0 / 1e6;
    else if (key == "VmHWM:" && status >> kb)
      m.hwm_mb = kb * 1024.0 / 1e6;
  }
  return m;
}

std::string cpu_model() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

// ---- the methods -------------------------------------------------------------------------------

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// One streaming pass over the database with the same threads: the bandwidth floor. Eigen's sum
// is vectorised; chunks of 1 MiB go to whichever worker is free.
double floor_pass(platform::WorkerPool& pool, const float* data, std::size_t count,
                  std::vector<double>& partial) {
  constexpr std::size_t kChunk = std::size_t{1} << 18;
  const std::size_t chunks = (count + kChunk - 1) / kChunk;
  partial.assign(chunks, 0.0);
  pool.parallel_for(chunks, 1, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t c = b; c < e; ++c) {
      const std::size_t n = std::min(kChunk, count - c * kChunk);
      partial[c] =
          Eigen::Map<const Eigen::VectorXf>(data + c * kChunk, static_cast<Eigen::Index>(n)).sum();
    }
  });
  double total = 0;
  for (const double p : partial) total += p;
  return total;
}

// The plain double loop: float accumulation, strict < so ties go to the lower row.
void plain_match(platform::WorkerPool& pool, const DescriptorDatabase& db,
                 const DescriptorBlock& queries, std::vector<Match2>& out) {
  out.assign(queries.rows(), Match2{});
  const std::size_t nd = db.size();
  pool.parallel_for(queries.rows(), 1, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) {
      const float* q = queries.row(i).data();
      float d1 = INFINITY, d2 = INFINITY;
      uint32_t r1 = kNoRow, r2 = kNoRow;
      for (std::size_t r = 0; r < nd; ++r) {
        const float* d = db.data() + r * kDims;
        float s = 0.0f;
        for (int k = 0; k < kDims; ++k) {
          const float diff = q[k] - d[k];
          s += diff * diff;
        }
        if (s < d1) {
          d2 = d1, r2 = r1, d1 = s, r1 = static_cast<uint32_t>(r);
        } else if (s < d2) {
          d2 = s, r2 = static_cast<uint32_t>(r);
        }
      }
      out[i] = Match2{r1, r2, std::sqrt(d1), std::sqrt(d2)};
    }
  });
}

#if defined(ISHOT_HAVE_FAISS) || defined(ISHOT_HAVE_HNSWLIB)
// From squared distances, ascending: the Match2 the others are compared in.
Match2 from_squared(int64_t r1, float s1, int64_t r2, float s2) {
  Match2 m;
  if (r1 >= 0) m.best = static_cast<uint32_t>(r1), m.best_dist = std::sqrt(std::max(s1, 0.0f));
  if (r2 >= 0) m.second = static_cast<uint32_t>(r2), m.second_dist = std::sqrt(std::max(s2, 0.0f));
  return m;
}
#endif

// ---- the table ---------------------------------------------------------------------------------

struct Row {
  std::string method;
  std::size_t batch = 0;
  std::vector<double> ms;               // per batch and repeat
  double recall2 = -1, tau_equal = -1;  // < 0: not measured
  double build_s = -1, memory_mb = -1;
  std::string note;
  bool installed = true;
};

double best(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }

// recall@2 (share of the exact two rows found) and share of queries whose tau is within 1e-6.
void compare(const std::vector<Match2>& exact, const std::vector<Match2>& got, Row& row) {
  double found = 0, tau_equal = 0;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    const Match2& x = exact[i];
    const Match2& g = got[i];
    for (const uint32_t r : {x.best, x.second}) found += (r == g.best || r == g.second) ? 1 : 0;
    tau_equal += std::abs(static_cast<double>(x.tau()) - g.tau()) <= kTauTolerance ? 1 : 0;
  }
  row.recall2 = found / (2.0 * static_cast<double>(exact.size()));
  row.tau_equal = tau_equal / static_cast<double>(exact.size());
}

void print_table(const std::vector<Row>& rows, double floor_ms) {
  std::printf(
      "\n| method | queries | ms per batch (best) | median | x floor | recall@2 | tau equal "
      "| build s | memory MB | note |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
  auto opt = [](double v, const char* fmt) {
    if (v < 0) return std::string("-");
    char buf[32];
    std::snprintf(buf, sizeof buf, fmt, v);
    return std::string(buf);
  };
  for (const Row& r : rows) {
    if (r.ms.empty()) {
      std::printf("| %s | %zu | %s | | | | | | | %s |\n", r.method.c_str(), r.batch,
                  r.installed ? "skipped" : "not installed", r.note.c_str());
      continue;
    }
    const double b = best(r.ms);
    std::printf("| %s | %zu | %.1f | %.1f | %.2f | %s | %s | %s | %s | %s |\n", r.method.c_str(),
                r.batch, b, platform::median(r.ms), b / floor_ms, opt(r.recall2, "%.4f").c_str(),
                opt(r.tau_equal, "%.4f").c_str(), opt(r.build_s, "%.1f").c_str(),
                opt(r.memory_mb, "%.0f").c_str(), r.note.c_str());
  }
}

int run(const Options& o) {
  std::printf(
      "bench_match: %zu rows x %d dims (%.0f MB fp32), %d batches of %zu queries, "
      "large batch %zu, %d threads, %d repeats, seed %llu\n",
      o.rows, kDims, static_cast<double>(o.rows) * kDims * 4 / 1e6, o.batches, o.queries_per_batch,
      o.large_batch, o.threads, o.repeats, static_cast<unsigned long long>(o.seed));
  std::printf("machine: nproc %u, %s\n", std::thread::hardware_concurrency(), cpu_model().c_str());

  platform::ThreadFactory factory;
  platform::WorkerPool pool(factory, {.workers = o.threads, .name = "bench-match"});

  // The database, made in one block and added once (one allocation), then the block freed.
  const Memory m0 = memory();
  auto t0 = Clock::now();
  DescriptorDatabase db(kDims);
  {
    DescriptorBlock block(o.rows, kDims);
    pool.parallel_for(o.rows, 512, [&](std::size_t b, std::size_t e, int) {
      for (std::size_t r = b; r < e; ++r) make_row(o.seed, 1, r, block.row(r).data());
    });
    db.add_place(block, 0);
  }
  localizer::Matcher matcher(localizer::MatcherConfig{}, o.threads);
  // The same matcher made to cut the batch into one query tile per worker, each streaming the
  // whole database (what match() did for small batches before it split the database instead).
  const auto per_worker_tile =
      static_cast<int>((o.queries_per_batch + static_cast<std::size_t>(o.threads) - 1) / o.threads);
  localizer::Matcher query_split(localizer::MatcherConfig{.query_tile = per_worker_tile},
                                 o.threads);
  // The same matcher without the small-batch kernel: Eigen's product for every tile.
  localizer::Matcher eigen_only(localizer::MatcherConfig{.allow_simd = false}, o.threads);
  const double db_build_s = ms_since(t0) / 1e3;
  const Memory m1 = memory();
  std::printf("database + matcher: %.1f s to make, RSS %.0f MB (+%.0f), peak %.0f MB\n", db_build_s,
              m1.rss_mb, m1.rss_mb - m0.rss_mb, m1.hwm_mb);

  // Query batches (the last one the large batch), with the source row each came from.
  std::vector<DescriptorBlock> batches;
  std::vector<uint32_t> sources;
  uint64_t next_query = 0;
  auto add_batch = [&](std::size_t n) {
    DescriptorBlock q(n, kDims);
    for (std::size_t i = 0; i < n; ++i) {
      uint32_t src = 0;
      make_query(o.seed, next_query++, o.rows, db, q.row(i).data(), &src);
      sources.push_back(src);
    }
    batches.push_back(std::move(q));
  };
  for (int b = 0; b < o.batches; ++b) add_batch(o.queries_per_batch);
  const bool large = !o.skipped("large") && o.large_batch > 0;
  if (large) add_batch(o.large_batch);
  const auto nb = static_cast<std::size_t>(o.batches);

  std::vector<Row> table;
  Row floor_row{"memory floor: one pass (sum)", 0, {}, -1, -1, -1, -1, "same threads"};
  Row ours{"ours: Matcher::match (exact)",
           o.queries_per_batch,
           {},
           1,
           1,
           db_build_s,
           m1.rss_mb - m0.rss_mb,
           ""};
  Row ours_split{"ours, queries split per worker", o.queries_per_batch, {}, -1, -1, -1, -1,
                 "query_tile = batch / threads"};
  std::vector<std::vector<Match2>> split_got(batches.size());
  Row ours_eigen{"ours, Eigen product", o.queries_per_batch, {}, -1, -1, -1, -1,
                 "allow_simd = false"};
  std::vector<std::vector<Match2>> eigen_got(batches.size());
  Row ours_large{"ours: Matcher::match (exact)", o.large_batch, {}, 1, 1, -1, -1, ""};
  std::vector<std::vector<Match2>> exact(batches.size());
  std::vector<Match2> got;
  std::vector<double> partial;
  double checksum = 0;

  // ---- FAISS and hnswlib indexes (built before timing, memory after each) ----
#ifdef ISHOT_HAVE_FAISS
  omp_set_num_threads(o.threads);
  Row faiss_row{"FAISS IndexFlatL2 k=2 (exact)", o.queries_per_batch, {}, -1, -1, -1, -1,
                "OpenMP threads = --threads"};
  faiss::IndexFlatL2 faiss_index(kDims);
  if (!o.skipped("faiss")) {
    const Memory f0 = memory();
    t0 = Clock::now();
    faiss_index.add(static_cast<faiss::Index::idx_t>(db.size()), db.data());
    faiss_row.build_s = ms_since(t0) / 1e3;
    faiss_row.memory_mb = memory().rss_mb - f0.rss_mb;
  }
  Row faiss_large{"FAISS IndexFlatL2 k=2 (exact)", o.large_batch, {}, -1, -1, -1, -1,
                  "BLAS path (>= 20 queries)"};
  std::vector<float> faiss_d;
  std::vector<faiss::Index::idx_t> faiss_i;
  auto faiss_search = [&](const DescriptorBlock& q, std::vector<Match2>& out) {
    const std::size_t n = q.rows();
    faiss_d.resize(2 * n);
    faiss_i.resize(2 * n);
    faiss_index.search(static_cast<faiss::Index::idx_t>(n), q.data(), 2, faiss_d.data(),
                       faiss_i.data());
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      out[i] = from_squared(faiss_i[2 * i], faiss_d[2 * i], faiss_i[2 * i + 1], faiss_d[2 * i + 1]);
  };
  std::vector<std::vector<Match2>> faiss_got(batches.size());
#else
  Row faiss_row{"FAISS IndexFlatL2 k=2 (exact)",
                o.queries_per_batch,
                {},
                -1,
                -1,
                -1,
                -1,
                "apt-get install libfaiss-dev, reconfigure",
                false};
#endif
#ifdef ISHOT_HAVE_HNSWLIB
  constexpr std::size_t kHnswM = 16, kHnswEfConstruction = 200, kHnswEf = 64;
  std::unique_ptr<hnswlib::L2Space> space;
  std::unique_ptr<hnswlib::HierarchicalNSW<float>> hnsw;
  Row hnsw_row{"hnswlib HNSW M=16 efC=200 ef=64", o.queries_per_batch, {}, -1, -1, -1, -1,
               "approximate; build on --threads"};
  if (!o.skipped("hnsw")) {
    const Memory h0 = memory();
    t0 = Clock::now();
    space = std::make_unique<hnswlib::L2Space>(kDims);
    hnsw = std::make_unique<hnswlib::HierarchicalNSW<float>>(space.get(), db.size(), kHnswM,
                                                             kHnswEfConstruction, o.seed);
    // addPoint is thread-safe; the insertion order (and so the graph) depends on the schedule.
    hnsw->addPoint(db.data(), 0);
    pool.parallel_for(db.size() - 1, 64, [&](std::size_t b, std::size_t e, int) {
      for (std::size_t r = b + 1; r < e + 1; ++r) hnsw->addPoint(db.data() + r * kDims, r);
    });
    hnsw->setEf(kHnswEf);
    hnsw_row.build_s = ms_since(t0) / 1e3;
    hnsw_row.memory_mb = memory().rss_mb - h0.rss_mb;
    std::printf("hnswlib built in %.1f s\n", hnsw_row.build_s);
  }
  auto hnsw_search = [&](const DescriptorBlock& q, std::vector<Match2>& out) {
    out.resize(q.rows());
    pool.parallel_for(q.rows(), 1, [&](std::size_t b, std::size_t e, int) {
      for (std::size_t i = b; i < e; ++i) {
        auto result = hnsw->searchKnn(q.row(i).data(), 2);  // max-heap: farthest on top
        int64_t r[2] = {-1, -1};
        float s[2] = {0, 0};
        for (int k = static_cast<int>(result.size()) - 1; k >= 0; --k) {
          s[k] = result.top().first;
          r[k] = static_cast<int64_t>(result.top().second);
          result.pop();
        }
        out[i] = from_squared(r[0], s[0], r[1], s[1]);
      }
    });
  };
  std::vector<std::vector<Match2>> hnsw_got(batches.size());
#else
  Row hnsw_row{"hnswlib HNSW M=16 efC=200 ef=64",
               o.queries_per_batch,
               {},
               -1,
               -1,
               -1,
               -1,
               "apt-get install libhnswlib-dev, reconfigure",
               false};
#endif

  // ---- timed repeats, methods interleaved ----
  std::size_t fallbacks = 0;
  for (int rep = 0; rep < o.repeats; ++rep) {
    for (std::size_t b = 0; b < nb; ++b) {
      t0 = Clock::now();
      checksum += floor_pass(pool, db.data(), db.size() * kDims, partial);
      floor_row.ms.push_back(ms_since(t0));

      t0 = Clock::now();
      matcher.match(db, batches[b], pool, exact[b]);
      ours.ms.push_back(ms_since(t0));
      fallbacks += matcher.last_exact_fallbacks();
      t0 = Clock::now();
      eigen_only.match(db, batches[b], pool, eigen_got[b]);
      ours_eigen.ms.push_back(ms_since(t0));
      if (o.threads > 1) {
        t0 = Clock::now();
        query_split.match(db, batches[b], pool, split_got[b]);
        ours_split.ms.push_back(ms_since(t0));
      }
#ifdef ISHOT_HAVE_FAISS
      if (!o.skipped("faiss")) {
        t0 = Clock::now();
        faiss_search(batches[b], faiss_got[b]);
        faiss_row.ms.push_back(ms_since(t0));
      }
#endif
#ifdef ISHOT_HAVE_HNSWLIB
      if (hnsw) {
        t0 = Clock::now();
        hnsw_search(batches[b], hnsw_got[b]);
        hnsw_row.ms.push_back(ms_since(t0));
      }
#endif
    }
    std::printf("repeat %d/%d: floor %.1f ms, ours %.1f ms (best so far)\n", rep + 1, o.repeats,
                best(floor_row.ms), best(ours.ms));
    std::fflush(stdout);
  }
  // The large batch: fewer repeats (FAISS's BLAS path on the reference BLAS is slow).
  if (large) {
    const int large_repeats = std::max(1, o.repeats / 2);
    for (int rep = 0; rep < large_repeats; ++rep) {
      t0 = Clock::now();
      matcher.match(db, batches[nb], pool, exact[nb]);
      ours_large.ms.push_back(ms_since(t0));
      fallbacks += matcher.last_exact_fallbacks();
#ifdef ISHOT_HAVE_FAISS
      if (!o.skipped("faiss")) {
        t0 = Clock::now();
        faiss_search(batches[nb], faiss_got[nb]);
        faiss_large.ms.push_back(ms_since(t0));
      }
#endif
    }
  }

  // ---- the plain loop, once, and the checks ----
  Row plain{"plain brute force (double loop, float)",
            o.queries_per_batch,
            {},
            -1,
            -1,
            -1,
            -1,
            "1 repeat"};
  std::size_t mismatches = 0, checked = 0, true_found = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    for (std::size_t i = 0; i < exact[b].size(); ++i)
      true_found += exact[b][i].best == sources[b * o.queries_per_batch + i] ? 1 : 0;
  }
  if (!o.skipped("plain")) {
    std::vector<Match2> all_exact, all_plain;
    for (std::size_t b = 0; b < nb; ++b) {
      t0 = Clock::now();
      plain_match(pool, db, batches[b], got);
      plain.ms.push_back(ms_since(t0));
      all_exact.insert(all_exact.end(), exact[b].begin(), exact[b].end());
      all_plain.insert(all_plain.end(), got.begin(), got.end());
    }
    compare(all_exact, all_plain, plain);
    for (std::size_t i = 0; i < all_exact.size(); ++i) {
      ++checked;
      if (all_exact[i].best != all_plain[i].best || all_exact[i].second != all_plain[i].second) {
        ++mismatches;
        std::printf("mismatch query %zu: ours %u/%u (%.7f/%.7f), plain %u/%u (%.7f/%.7f)\n", i,
                    all_exact[i].best, all_exact[i].second, all_exact[i].best_dist,
                    all_exact[i].second_dist, all_plain[i].best, all_plain[i].second,
                    all_plain[i].best_dist, all_plain[i].second_dist);
      }
    }
  }
  auto concat = [&](const std::vector<std::vector<Match2>>& v, std::size_t from, std::size_t to) {
    std::vector<Match2> all;
    for (std::size_t b = from; b < to; ++b) all.insert(all.end(), v[b].begin(), v[b].end());
    return all;
  };
  const std::vector<Match2> exact_small = concat(exact, 0, nb);
#ifdef ISHOT_HAVE_FAISS
  if (!faiss_row.ms.empty()) compare(exact_small, concat(faiss_got, 0, nb), faiss_row);
  if (!faiss_large.ms.empty()) compare(exact[nb], faiss_got[nb], faiss_large);
#endif
#ifdef ISHOT_HAVE_HNSWLIB
  if (!hnsw_row.ms.empty()) compare(exact_small, concat(hnsw_got, 0, nb), hnsw_row);
#endif

  const double floor_ms = best(floor_row.ms);
  const double bytes = static_cast<double>(db.size()) * kDims * sizeof(float);
  floor_row.note =
      "same threads, " + std::to_string(static_cast<int>(bytes / floor_ms / 1e6 + 0.5)) + " GB/s";
  table.push_back(floor_row);
  if (!o.skipped("plain")) table.push_back(plain);
  table.push_back(ours);
  compare(exact_small, concat(eigen_got, 0, nb), ours_eigen);
  table.push_back(ours_eigen);
  if (!ours_split.ms.empty()) {
    compare(exact_small, concat(split_got, 0, nb), ours_split);
    table.push_back(ours_split);
  }
  table.push_back(faiss_row);
  table.push_back(hnsw_row);
  if (large) {
    table.push_back(ours_large);
#ifdef ISHOT_HAVE_FAISS
    if (!faiss_large.ms.empty()) table.push_back(faiss_large);
#endif
  }
  print_table(table, floor_ms);
  // The kernel and Eigen's product must give the same Match2 (exact recompute), bit for bit.
  std::size_t eigen_differ = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    for (std::size_t i = 0; i < exact[b].size(); ++i) {
      const Match2& x = exact[b][i];
      const Match2& e = eigen_got[b][i];
      if (x.best != e.best || x.second != e.second || x.best_dist != e.best_dist ||
          x.second_dist != e.second_dist)
        ++eigen_differ;
    }
  }
  std::printf("\nours vs Eigen product: %zu queries differ (rows or distances)", eigen_differ);
  std::printf("\nours vs plain brute force: %zu mismatches (best or second row) in %zu queries%s\n",
              mismatches, checked, o.skipped("plain") ? " (plain skipped)" : "");
  std::printf(
      "ours: best row = the query's source row for %zu of %zu queries; exact fallbacks "
      "%zu; tau of the small batches: ",
      true_found, exact_small.size(), fallbacks);
  std::vector<double> taus;
  for (const Match2& m : exact_small) taus.push_back(m.tau());
  std::sort(taus.begin(), taus.end());
  std::printf("min %.3f, median %.3f, max %.3f\n", taus.front(), platform::median(taus),
              taus.back());
  const Memory m_end = memory();
  std::printf("RSS at the end %.0f MB, peak %.0f MB (checksum %.3g)\n", m_end.rss_mb, m_end.hwm_mb,
              checksum);
  return mismatches == 0 && eigen_differ == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_match: %s\n", e.what());
    return 2;
  }
}
