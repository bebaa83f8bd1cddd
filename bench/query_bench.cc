// motiondb_bench_query: top-10 search in one phase index at N points, at the raw 69 dimensions and
// at the model's output dimensions (RBM 750, metric-scaled), for motiondb's PhaseIndex (exact and
// kAuto-chosen approximate), FLANN's LinearIndex, a blocked Eigen brute force written here, and
// FLANN k-d forest / k-means trees with PhaseIndex's default parameters over a range of `checks`;
// recall@10 against the exact scan, and the exact scan against the memory-bandwidth bound.
//
//   motiondb_bench_query --store SRC.db [--sizes 10000,100000] [--dims 69,750] [--phase P3]
//                        [--queries 200] [--jitter 0.1] [--checks 16,32,...] [--no-kmeans]
//
// Data (realistic distribution): the raw 69 features of SRC.db's five-phase segments of one phase
// (default: the most populous) are replicated to N rows, each copy plus Gaussian noise of
// `jitter` x the feature's standard deviation, rows shuffled. The 69-d points are those rows
// standardized with the model's mean and stddev; the model-d points are Model::embed of the same
// rows (sqrt(a) * rbm(standardize(x)), what `motiondb index` indexes), so that they lie on the
// image of the real 69-d distribution. Queries are fresh jittered copies (another seed), never in
// the index. SRC.db needs a model (`motiondb index --db SRC.db`; tools/bench.sh does it).
//
// Times are thread CPU time (the machine is shared; wall time there is mostly waiting), one
// thread (Eigen and FLANN), per query. "Exact batch" runs all queries in
// one search_batch call; "exact single" calls search() per query, which must read every point
// once: its bound is N * d * 4 bytes / memcpy bandwidth (bytes copied per second, measured in this
// run).
#include <Eigen/Core>
#include <algorithm>
#include <cstdio>
#include <flann/flann.hpp>
#include <numeric>
#include <queue>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "bench_util.h"
#include "motiondb/model.h"
#include "motiondb/phase_index.h"
#include "motiondb/store.h"

namespace mb = motiondb::bench;
using motiondb::IndexMatrix;

namespace {

using IdLists = std::vector<std::vector<std::int64_t>>;

std::vector<long long> parse_list(const std::string& text) {
  std::vector<long long> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(std::stoll(item));
  }
  return out;
}

double recall_at(const IdLists& approx, const IdLists& exact, std::size_t k) {
  double hits = 0;
  for (std::size_t q = 0; q < exact.size(); ++q) {
    std::set<std::int64_t> truth(exact[q].begin(), exact[q].begin() + std::min(k, exact[q].size()));
    for (std::size_t i = 0; i < std::min(k, approx[q].size()); ++i)
      hits += static_cast<double>(truth.count(approx[q][i]));
  }
  return hits / static_cast<double>(exact.size() * k);
}

// Rows of the points matrix the ids name: row i is segment id i here.
IdLists ids_of(const std::vector<std::vector<motiondb::Neighbour>>& lists) {
  IdLists out;
  for (const auto& list : lists) {
    out.emplace_back();
    for (const motiondb::Neighbour& n : list) out.back().push_back(n.segment_id);
  }
  return out;
}

// The plain blocked brute force: squared distances |x|^2 - 2 x.q + |q|^2 by a float GEMM over
// blocks of rows, a bounded max-heap per query. What a competent hand-written scan does.
IdLists eigen_brute_force(const IndexMatrix& points, const IndexMatrix& queries, int k) {
  const Eigen::Index n = points.rows();
  const Eigen::Index block = 4096;
  const Eigen::VectorXf qnorm = queries.rowwise().squaredNorm();
  using Entry = std::pair<float, std::int64_t>;
  std::vector<std::priority_queue<Entry>> heaps(static_cast<std::size_t>(queries.rows()));
  Eigen::MatrixXf dots;
  for (Eigen::Index begin = 0; begin < n; begin += block) {
    const Eigen::Index rows = std::min(block, n - begin);
    const auto x = points.middleRows(begin, rows);
    dots.noalias() = queries * x.transpose();  // queries x rows
    const Eigen::VectorXf xnorm = x.rowwise().squaredNorm();
    for (Eigen::Index q = 0; q < queries.rows(); ++q) {
      auto& heap = heaps[static_cast<std::size_t>(q)];
      for (Eigen::Index r = 0; r < rows; ++r) {
        const float d = xnorm(r) - 2 * dots(q, r) + qnorm(q);
        if (static_cast<int>(heap.size()) < k) {
          heap.emplace(d, begin + r);
        } else if (d < heap.top().first) {
          heap.pop();
          heap.emplace(d, begin + r);
        }
      }
    }
  }
  IdLists out;
  for (auto& heap : heaps) {
    std::vector<std::int64_t> ids;
    while (!heap.empty()) {
      ids.push_back(heap.top().second);
      heap.pop();
    }
    std::reverse(ids.begin(), ids.end());
    out.push_back(std::move(ids));
  }
  return out;
}

template <typename FlannIndex>
IdLists flann_search(FlannIndex& index, const IndexMatrix& queries, int k, int checks) {
  flann::Matrix<float> q(const_cast<float*>(queries.data()),
                         static_cast<std::size_t>(queries.rows()),
                         static_cast<std::size_t>(queries.cols()));
  std::vector<std::vector<std::size_t>> indices;
  std::vector<std::vector<float>> dists;
  flann::SearchParams params(checks);
  params.cores = 1;
  index.knnSearch(q, indices, dists, static_cast<std::size_t>(k), params);
  IdLists out;
  for (const auto& row : indices) out.emplace_back(row.begin(), row.end());
  return out;
}

struct Row {
  std::string method;
  std::string params;
  double build_s = -1;
  double us_per_query = 0;
  double recall = 1;
  double speedup = 0;  // exact batch time / this time
};

void print_rows(const std::vector<Row>& rows) {
  std::printf("  %-30s %-26s %9s %12s %9s %9s\n", "method", "parameters", "build s", "us/query",
              "recall@10", "vs exact");
  for (const Row& r : rows) {
    char build[32] = "-";
    if (r.build_s >= 0) std::snprintf(build, sizeof(build), "%.2f", r.build_s);
    std::printf("  %-30s %-26s %9s %12.1f %9.3f %8.1fx\n", r.method.c_str(), r.params.c_str(),
                build, r.us_per_query, r.recall, r.speedup);
  }
}

// What the exact rows give every other row: the true neighbours and the exact times.
struct ExactTimes {
  IdLists truth;
  double batch = 0;   // seconds per query of search_batch
  double single = 0;  // seconds per query of search, one query a call
};

// motiondb exact, batch and one query a call (which must agree).
ExactTimes exact_rows(const IndexMatrix& points, const IndexMatrix& queries,
                      const std::vector<std::int64_t>& ids, const motiondb::IndexIdentity& identity,
                      int k, std::vector<Row>* rows) {
  const std::int64_t n = points.rows();
  const double nq = static_cast<double>(queries.rows());
  motiondb::IndexBuildOptions exact_options;
  exact_options.algorithm = motiondb::IndexAlgorithm::kLinear;
  double t0 = mb::thread_cpu_seconds();
  motiondb::PhaseIndex exact =
      mb::take_or_die(motiondb::PhaseIndex::build(points, ids, identity, exact_options), "exact");
  const double exact_build = mb::thread_cpu_seconds() - t0;
  ExactTimes out;
  t0 = mb::thread_cpu_seconds();
  const auto exact_lists = mb::take_or_die(exact.search_batch(queries, k), "exact search");
  out.batch = (mb::thread_cpu_seconds() - t0) / nq;
  out.truth = ids_of(exact_lists);
  rows->push_back({"motiondb exact (search_batch)", "linear", exact_build, out.batch * 1e6, 1, 1});

  const int singles =
      static_cast<int>(std::min<Eigen::Index>(queries.rows(), n >= 500000 ? 5 : 20));
  t0 = mb::thread_cpu_seconds();
  for (int q = 0; q < singles; ++q) {
    const auto one = mb::take_or_die(exact.search(queries.row(q), k), "exact single");
    if (one.size() != static_cast<std::size_t>(k) || one[0].segment_id != out.truth[q][0]) {
      std::fprintf(stderr, "exact single and batch disagree\n");
      std::exit(1);
    }
  }
  out.single = (mb::thread_cpu_seconds() - t0) / singles;
  rows->push_back({"motiondb exact (search)", "linear, 1 query/call", -1, out.single * 1e6, 1,
                   out.batch / out.single});
  return out;
}

// FLANN's linear scan over the first queries (it is slow).
void flann_linear_row(flann::Matrix<float>& data, const IndexMatrix& queries,
                      const ExactTimes& exact, int k, std::vector<Row>* rows) {
  flann::LinearIndex<flann::L2<float>> linear(data);
  linear.buildIndex();
  const Eigen::Index lq = std::min<Eigen::Index>(queries.rows(), data.rows >= 500000 ? 50 : 200);
  const IndexMatrix some = queries.topRows(lq);
  const double t0 = mb::thread_cpu_seconds();
  const IdLists lin = flann_search(linear, some, k, -1);
  const double lin_t = (mb::thread_cpu_seconds() - t0) / static_cast<double>(lq);
  const IdLists truth_some(exact.truth.begin(), exact.truth.begin() + lq);
  rows->push_back({"FLANN LinearIndex", std::to_string(lq) + " queries", -1, lin_t * 1e6,
                   recall_at(lin, truth_some, k), exact.batch / lin_t});
}

// motiondb kAuto (what `motiondb index` builds), with its tuning trials; the index it chose.
motiondb::PhaseIndex auto_row(const IndexMatrix& points, const IndexMatrix& queries,
                              const std::vector<std::int64_t>& ids,
                              const motiondb::IndexIdentity& identity, const ExactTimes& exact,
                              int k, std::vector<Row>* rows) {
  motiondb::IndexBuildOptions auto_options;
  double t0 = mb::thread_cpu_seconds();
  motiondb::PhaseIndex chosen =
      mb::take_or_die(motiondb::PhaseIndex::build(points, ids, identity, auto_options), "auto");
  const double auto_build = mb::thread_cpu_seconds() - t0;
  t0 = mb::thread_cpu_seconds();
  const auto auto_lists = mb::take_or_die(chosen.search_batch(queries, k), "auto search");
  const double auto_t = (mb::thread_cpu_seconds() - t0) / static_cast<double>(queries.rows());
  const motiondb::IndexHeaderInfo& info = chosen.info();
  std::string params = motiondb::index_algorithm_name(info.algorithm);
  if (info.algorithm == motiondb::IndexAlgorithm::kKdTree) {
    params += " " + std::to_string(info.kdtree_trees) + " trees";
  } else if (info.algorithm == motiondb::IndexAlgorithm::kKMeans) {
    params += " b" + std::to_string(info.kmeans_branching) + " i" +
              std::to_string(info.kmeans_iterations);
  }
  if (info.search_checks > 0) params += ", checks " + std::to_string(info.search_checks);
  rows->push_back({"motiondb kAuto (index default)", params, auto_build, auto_t * 1e6,
                   recall_at(ids_of(auto_lists), exact.truth, k), exact.batch / auto_t});
  return chosen;
}

// FLANN structures with PhaseIndex's default parameters, over the checks ladder.
void flann_structure_rows(flann::Matrix<float>& data, const IndexMatrix& queries,
                          const ExactTimes& exact, int k, const std::vector<long long>& checks_list,
                          bool with_kmeans, std::vector<Row>* rows) {
  const double nq = static_cast<double>(queries.rows());
  struct Structure {
    const char* name;
    flann::IndexParams params;
    std::string desc;
  };
  std::vector<Structure> structures = {
      {"FLANN k-d forest", flann::KDTreeIndexParams(4), "4 trees"}};
  if (with_kmeans) {
    structures.push_back({"FLANN k-means tree", flann::KMeansIndexParams(32, 7), "b32 i7"});
  }
  for (const Structure& s : structures) {
    flann::Index<flann::L2<float>> index(data, s.params);
    double t0 = mb::thread_cpu_seconds();
    index.buildIndex();
    const double build = mb::thread_cpu_seconds() - t0;
    for (long long checks : checks_list) {
      t0 = mb::thread_cpu_seconds();
      const IdLists found = flann_search(index, queries, k, static_cast<int>(checks));
      const double t = (mb::thread_cpu_seconds() - t0) / nq;
      rows->push_back({s.name, s.desc + ", checks " + std::to_string(checks),
                       checks == checks_list.front() ? build : -1, t * 1e6,
                       recall_at(found, exact.truth, k), exact.batch / t});
      if (t > 2 * exact.batch) break;  // past this point the curve only gets slower
    }
  }
}

// kAuto's tuning trials, the memory-bandwidth bound of a scan and the peak RSS.
void print_trials_and_bound(const motiondb::PhaseIndex& chosen, const IndexMatrix& points,
                            const ExactTimes& exact, double bandwidth) {
  if (!chosen.tuning_trials().empty()) {
    std::printf(
        "  kAuto's own tuning trials (held-out rows of the index, exact = its batch scan):\n");
    for (const motiondb::IndexTuningTrial& trial : chosen.tuning_trials()) {
      std::printf(
          "    %-7s checks %5d  recall %.3f  %9.1f us  exact %9.1f us  %5.1fx  build %.2f s\n",
          motiondb::index_algorithm_name(trial.algorithm), trial.checks, trial.recall,
          trial.seconds_per_query * 1e6, trial.exact_seconds_per_query * 1e6,
          trial.exact_seconds_per_query / std::max(trial.seconds_per_query, 1e-12),
          trial.build_seconds);
    }
  }
  const double bytes = 4.0 * static_cast<double>(points.size());
  const double bound = bytes / bandwidth;
  std::printf(
      "  bandwidth bound: %.0f MB / %.2f GB/s = %.1f us per single query; exact single "
      "%.1f us = %.2fx the bound; exact batch %.1f us = %.2fx the bound\n",
      bytes / 1e6, bandwidth / 1e9, bound * 1e6, exact.single * 1e6, exact.single / bound,
      exact.batch * 1e6, exact.batch / bound);
  std::printf("  peak RSS so far %.0f MiB\n", mb::peak_rss_mib());
}

void bench_one(const IndexMatrix& points, const IndexMatrix& queries, int phase,
               const std::vector<long long>& checks_list, bool with_kmeans, double bandwidth) {
  const int k = 10;
  const std::int64_t n = points.rows();
  std::printf("\n[N = %lld, d = %ld, %ld queries, k = %d, %.0f MB of points]\n",
              static_cast<long long>(n), static_cast<long>(points.cols()),
              static_cast<long>(queries.rows()), k, 4.0 * static_cast<double>(points.size()) / 1e6);
  std::fflush(stdout);
  std::vector<std::int64_t> ids(static_cast<std::size_t>(n));
  std::iota(ids.begin(), ids.end(), 0);
  motiondb::IndexIdentity identity;
  identity.phase = static_cast<std::uint32_t>(phase);
  std::vector<Row> rows;
  const ExactTimes exact = exact_rows(points, queries, ids, identity, k, &rows);

  // Blocked Eigen brute force.
  const double t0 = mb::thread_cpu_seconds();
  const IdLists eigen = eigen_brute_force(points, queries, k);
  const double eigen_t = (mb::thread_cpu_seconds() - t0) / static_cast<double>(queries.rows());
  rows.push_back({"Eigen blocked brute force", "4096-row blocks", -1, eigen_t * 1e6,
                  recall_at(eigen, exact.truth, k), exact.batch / eigen_t});

  flann::Matrix<float> data(const_cast<float*>(points.data()), static_cast<std::size_t>(n),
                            static_cast<std::size_t>(points.cols()));
  flann_linear_row(data, queries, exact, k, &rows);
  const motiondb::PhaseIndex chosen = auto_row(points, queries, ids, identity, exact, k, &rows);
  flann_structure_rows(data, queries, exact, k, checks_list, with_kmeans, &rows);
  print_rows(rows);
  print_trials_and_bound(chosen, points, exact, bandwidth);
  std::fflush(stdout);
}

// The segments of the phase with a metric (`phase_text`, or any) that has the most; *phase is set
// to it. Empty if no phase with a metric has segments.
std::vector<motiondb::SegmentRecord> largest_phase(const motiondb::Store& store,
                                                   const motiondb::Model& model,
                                                   const std::string& phase_text,
                                                   motiondb::Phase* phase) {
  std::size_t best = 0;
  std::vector<motiondb::SegmentRecord> segments;
  for (int p = 1; p <= motiondb::kNumPhases; ++p) {
    const auto ph = static_cast<motiondb::Phase>(p);
    if (!model.has_metric(ph)) continue;
    if (!phase_text.empty() && phase_text != motiondb::phase_name(ph)) continue;
    auto list = mb::take_or_die(store.list_segments(motiondb::Scheme::kFivePhase, ph), "segments");
    if (list.size() > best) {
      best = list.size();
      *phase = ph;
      segments = std::move(list);
    }
  }
  return segments;
}

// The points and queries of `dim` ("69": standardized features; the model's output dimension:
// Model::embed; "rbm": Model::transform) from raw feature rows; false for another dimension.
bool project(const motiondb::Model& model, motiondb::Phase phase, const Eigen::MatrixXd& rows,
             const Eigen::MatrixXd& query_rows, const std::string& dim, IndexMatrix* points,
             IndexMatrix* queries) {
  const bool rbm_only = dim == "rbm";
  const long long d = rbm_only ? model.output_dimension() : std::stoll(dim);
  if (d == motiondb::kNumFeatures && !rbm_only) {
    const Eigen::RowVectorXd mean = model.mean().transpose();
    const Eigen::RowVectorXd inv = model.stddev().cwiseInverse().transpose();
    *points = ((rows.rowwise() - mean).array().rowwise() * inv.array()).matrix().cast<float>();
    *queries =
        ((query_rows.rowwise() - mean).array().rowwise() * inv.array()).matrix().cast<float>();
  } else if (d == model.output_dimension()) {
    const Eigen::Index n = rows.rows();
    points->resize(n, static_cast<Eigen::Index>(d));
    const Eigen::Index chunk = 20000;
    for (Eigen::Index b = 0; b < n; b += chunk) {
      const Eigen::Index m = std::min<Eigen::Index>(chunk, n - b);
      const Eigen::MatrixXd block = rows.middleRows(b, m);
      points->middleRows(b, m) =
          mb::take_or_die(rbm_only ? model.transform(block) : model.embed(block, phase), "embed")
              .cast<float>();
    }
    *queries = mb::take_or_die(
                   rbm_only ? model.transform(query_rows) : model.embed(query_rows, phase), "embed")
                   .cast<float>();
  } else {
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string store_path = mb::arg_value(argc, argv, "--store", "");
  if (store_path.empty()) {
    std::fprintf(stderr,
                 "usage: motiondb_bench_query --store SRC.db [--sizes N,...] [--dims "
                 "69,750] [--phase P3] [--queries 200] [--jitter 0.1] [--checks ...]\n");
    return 2;
  }
  const std::vector<long long> sizes =
      parse_list(mb::arg_value(argc, argv, "--sizes", "10000,100000"));
  // 69: standardized raw features; 750 (the model's output): Model::embed (RBM + metric scaling);
  // "rbm": the RBM output alone (Model::transform), without the metric's weights.
  std::vector<std::string> dims;
  {
    std::stringstream in(mb::arg_value(argc, argv, "--dims", "69,750,rbm"));
    std::string item;
    while (std::getline(in, item, ',')) dims.push_back(item);
  }
  const int num_queries = std::stoi(mb::arg_value(argc, argv, "--queries", "200"));
  const double jitter = std::stod(mb::arg_value(argc, argv, "--jitter", "0.1"));
  const std::vector<long long> checks =
      parse_list(mb::arg_value(argc, argv, "--checks", "16,32,64,128,256,512,1024,2048,4096"));
  const bool with_kmeans = !mb::has_flag(argc, argv, "--no-kmeans");
  Eigen::setNbThreads(1);

  const motiondb::Store store = mb::take_or_die(
      motiondb::Store::open(store_path, motiondb::StoreOptions::existing_read_only()),
      "open store");
  const auto model_id = mb::take_or_die(store.latest_model(), "latest model");
  if (!model_id.has_value()) {
    std::fprintf(stderr, "%s has no model: run `motiondb index --db %s`\n", store_path.c_str(),
                 store_path.c_str());
    return 1;
  }
  const motiondb::Model model = mb::take_or_die(store.load_model(*model_id), "load model");
  motiondb::Phase phase = motiondb::Phase::kP1;
  const std::vector<motiondb::SegmentRecord> segments =
      largest_phase(store, model, mb::arg_value(argc, argv, "--phase", ""), &phase);
  if (segments.empty()) {
    std::fprintf(stderr, "no segments of a phase with a metric\n");
    return 1;
  }
  Eigen::MatrixXd raw(static_cast<Eigen::Index>(segments.size()), motiondb::kNumFeatures);
  for (std::size_t i = 0; i < segments.size(); ++i) {
    raw.row(static_cast<Eigen::Index>(i)) = segments[i].features.transpose();
  }
  const double bandwidth = mb::memcpy_bandwidth();
  std::printf(
      "Query bench: phase %s of %s, %zu real segments (model %lld, output dim %d), "
      "jitter %.2f sd, memcpy %.2f GB/s (bytes copied/s, best of 5 x 256 MiB), 1 thread\n",
      motiondb::phase_name(phase), store_path.c_str(), segments.size(),
      static_cast<long long>(*model_id), model.output_dimension(), jitter, bandwidth / 1e9);

  for (long long n : sizes) {
    const Eigen::MatrixXd rows =
        mb::replicate_with_jitter(raw, n, jitter, 1000 + static_cast<std::uint64_t>(n));
    const Eigen::MatrixXd query_rows = mb::replicate_with_jitter(raw, num_queries, jitter, 7);
    for (const std::string& dim : dims) {
      IndexMatrix points, queries;
      const bool rbm_only = dim == "rbm";
      const long long d = rbm_only ? model.output_dimension() : std::stoll(dim);
      if (!project(model, phase, rows, query_rows, dim, &points, &queries)) {
        std::fprintf(stderr, "dimension %s is neither 69, rbm nor the model's %d\n", dim.c_str(),
                     model.output_dimension());
        return 2;
      }
      Eigen::Index nonzero = 0;
      for (Eigen::Index c = 0; c < points.cols(); ++c)
        nonzero += points.col(c).cwiseAbs().maxCoeff() > 0;
      std::printf("\n== %s: %s, %ld of %ld columns not identically zero\n", dim.c_str(),
                  rbm_only                      ? "RBM output (Model::transform), unweighted"
                  : d == motiondb::kNumFeatures ? "standardized raw features"
                                                : "Model::embed: sqrt(a) * RBM output",
                  static_cast<long>(nonzero), static_cast<long>(points.cols()));
      bench_one(points, queries, static_cast<int>(phase), checks, with_kmeans, bandwidth);
    }
  }
  return 0;
}
