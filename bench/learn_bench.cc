// motiondb_bench_learn: the training stages against their own floors, in one run.
//
//   motiondb_bench_learn --store SRC.db [--rows 20000] [--hidden 750] [--reps 3] [--extended]
//                        [--metric-c 0.01] [--metric-k 3]
//
// 1. One RBM epoch (Rbm::train, epochs = 1, the pipeline's options: 750 hidden units, batch 32,
//    CD-1, sampled hidden states) against plain Eigen GEMMs of the same FLOPs. Rows: the raw
//    features of SRC.db's five-phase segments (the 69, or with --extended the 133 of the default
//    model), replicated with 5% jitter to --rows. One CD-1 update of b rows with V visible and H
//    hidden units costs five matrix products of 2 b V H FLOPs each (v0 W, h W^T, v1 W, v0^T h0,
//    v1^T h1), so an epoch of n rows costs 10 n V H. The references do exactly those products
//    and nothing else, per 32-row batch, in single precision (the precision Rbm::train's
//    products run in: "its own GEMMs") and in double; and (n x V)(V x H) five times in one GEMM.
// 2. The metric solver (learn_metric) on the real rows of the most populous phase: the 133
//    standardized inputs clipped to +-3 (the no-rbm model's space), target-neighbour triplets
//    (k = --metric-k, 10 impostors, same hand), the Euclidean prior, C = --metric-c, the
//    pipeline's tolerance. Reported per pass against one evaluation pass (every triplet's delta
//    and margin once: what a pass cannot do with less).
// Times are thread CPU time (the machine is shared; wall time there is mostly waiting), one
// thread; the tables report the best of --reps.
#include <Eigen/Core>
#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "bench_util.h"
#include "motiondb/features.h"
#include "motiondb/metric.h"
#include "motiondb/model.h"
#include "motiondb/rbm.h"
#include "motiondb/store.h"

namespace mb = motiondb::bench;

namespace {

struct Rows {
  Eigen::MatrixXd raw;  // 69 or 133 columns
  std::vector<motiondb::Phase> phases;
  std::vector<int> labels, groups, hands;
};

Rows load_rows(const std::string& path, bool extended) {
  const motiondb::Store store = mb::take_or_die(
      motiondb::Store::open(path, motiondb::StoreOptions::existing_read_only()), "open");
  const auto segments =
      mb::take_or_die(store.list_segments(motiondb::Scheme::kFivePhase), "segments");
  const motiondb::FeatureSet set =
      extended ? motiondb::FeatureSet::kExtended : motiondb::FeatureSet::kPaper69;
  Rows out;
  out.raw.resize(static_cast<Eigen::Index>(segments.size()), motiondb::feature_set_dimension(set));
  std::map<std::string, int> label_of;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const motiondb::SegmentRecord& s = segments[i];
    out.raw.row(static_cast<Eigen::Index>(i)) =
        mb::take_or_die(motiondb::feature_row(set, s.features, s.extra), "features");
    out.phases.push_back(s.segment.phase);
    const std::string gesture = s.gesture.value_or("");
    out.labels.push_back(
        gesture.empty()
            ? -1
            : label_of.emplace(gesture, static_cast<int>(label_of.size())).first->second);
    out.groups.push_back(static_cast<int>(s.take_id));
    out.hands.push_back(static_cast<int>(s.segment.hand));
  }
  return out;
}

Eigen::MatrixXd standardized(const Eigen::MatrixXd& data, double clip) {
  const Eigen::RowVectorXd mean = data.colwise().mean();
  const Eigen::RowVectorXd sd =
      ((data.rowwise() - mean).array().square().colwise().mean().sqrt() + 1e-12).matrix();
  Eigen::MatrixXd z = ((data.rowwise() - mean).array().rowwise() / sd.array()).matrix();
  if (clip > 0) z = z.cwiseMax(-clip).cwiseMin(clip);
  return z;
}

// The five products of CD-1 per batch of `batch` rows, in the scalar type of `x`; seconds.
template <class Matrix>
double same_shape_products(const Matrix& x, Eigen::Index hidden, int batch, double* checksum) {
  const Eigen::Index n = x.rows(), v = x.cols();
  Matrix w = Matrix::Random(v, hidden) * static_cast<typename Matrix::Scalar>(0.01);
  Matrix h0(batch, hidden), recon(batch, v), h1(batch, hidden), grad(v, hidden);
  const double t0 = mb::thread_cpu_seconds();
  for (Eigen::Index b = 0; b < n; b += batch) {
    const Eigen::Index m = std::min<Eigen::Index>(batch, n - b);
    const auto v0 = x.middleRows(b, m);
    h0.topRows(m).noalias() = v0 * w;
    recon.topRows(m).noalias() = h0.topRows(m) * w.transpose();
    h1.topRows(m).noalias() = recon.topRows(m) * w;
    grad.noalias() = v0.transpose() * h0.topRows(m);
    grad.noalias() -= recon.topRows(m).transpose() * h1.topRows(m);
    *checksum += static_cast<double>(grad(0, 0)) * 1e-30;  // keeps the products observable
  }
  return mb::thread_cpu_seconds() - t0;
}

void rbm_epoch(const Rows& rows, long long n, int hidden, int reps) {
  const Eigen::MatrixXd data = mb::replicate_with_jitter(rows.raw, n, 0.05, 3);
  // Standardized, as Rbm::train sees it, so that the references' products stay finite.
  const Eigen::MatrixXd x = standardized(data, 0.0);
  const Eigen::MatrixXf xf = x.cast<float>();
  const Eigen::Index v = data.cols();
  const int batch = motiondb::pipeline_rbm_options().batch_size;
  const double flops = 10.0 * static_cast<double>(n) * static_cast<double>(v) * hidden;

  double rbm_best = 1e30, float_best = 1e30, double_best = 1e30, big_best = 1e30;
  double checksum = 0;
  for (int r = 0; r < reps; ++r) {
    motiondb::RbmOptions options = motiondb::pipeline_rbm_options();
    options.hidden = hidden;
    options.epochs = 1;
    double t0 = mb::thread_cpu_seconds();
    const motiondb::Rbm rbm = mb::take_or_die(motiondb::Rbm::train(data, options), "train");
    rbm_best = std::min(rbm_best, mb::thread_cpu_seconds() - t0);
    checksum += rbm.reconstruction_errors().front();
    float_best = std::min(float_best, same_shape_products(xf, hidden, batch, &checksum));
    double_best = std::min(double_best, same_shape_products(x, hidden, batch, &checksum));

    Eigen::MatrixXf w = Eigen::MatrixXf::Random(v, hidden) * 0.01f;
    Eigen::MatrixXf out(n, hidden);
    t0 = mb::thread_cpu_seconds();
    for (int i = 0; i < 5; ++i) {
      out.noalias() = xf * w;
      w(0, 0) += out(0, 0) * 1e-30f;
    }
    big_best = std::min(big_best, mb::thread_cpu_seconds() - t0);
    checksum += static_cast<double>(out(n - 1, hidden - 1));
  }
  std::printf(
      "\nRBM training: one epoch, %lld rows x %ld visible, %d hidden, batch %d, CD-1, "
      "%.2f GFLOP of products, best of %d (checksum %.3g)\n",
      n, static_cast<long>(v), hidden, batch, flops / 1e9, reps, checksum);
  std::printf("%-44s %10s %10s %14s\n", "run", "seconds", "GFLOP/s", "RBM / this");
  const struct {
    const char* name;
    double seconds;
  } table[] = {{"motiondb Rbm::train (1 epoch)", rbm_best},
               {"its GEMMs: same shapes, float (batch 32)", float_best},
               {"same shapes, double (batch 32)", double_best},
               {"one (n x V)(V x H) float GEMM x 5", big_best}};
  for (const auto& row : table) {
    std::printf("%-44s %10.3f %10.2f %13.2fx\n", row.name, row.seconds, flops / row.seconds / 1e9,
                rbm_best / row.seconds);
  }
  std::printf(
      "('RBM / this' = RBM time / this time: 1 means the epoch costs only these products; "
      "target <= 1.2 against its own float GEMMs)\n");
}

void metric_solver(const Rows& rows, double c, int k, int reps) {
  std::map<motiondb::Phase, std::vector<int>> of_phase;
  for (int r = 0; r < static_cast<int>(rows.phases.size()); ++r) {
    of_phase[rows.phases[static_cast<std::size_t>(r)]].push_back(r);
  }
  const std::vector<int>* biggest = &of_phase.begin()->second;
  for (const auto& [phase, members] : of_phase) {
    if (members.size() > biggest->size()) biggest = &members;
  }
  const Eigen::MatrixXd z = standardized(rows.raw(*biggest, Eigen::all), 3.0);
  std::vector<int> labels, groups, hands;
  for (const int r : *biggest) {
    labels.push_back(rows.labels[static_cast<std::size_t>(r)]);
    groups.push_back(rows.groups[static_cast<std::size_t>(r)]);
    hands.push_back(rows.hands[static_cast<std::size_t>(r)]);
  }
  motiondb::NeighbourTripletOptions neighbours;
  neighbours.targets = k;
  const std::vector<motiondb::Triplet> triplets = mb::take_or_die(
      motiondb::neighbour_triplets(z, labels, groups, hands, neighbours), "triplets");
  motiondb::MetricOptions options;
  options.c = c;
  options.prior_ones = static_cast<int>(z.cols());

  double solve_best = 1e30, pass_floor = 1e30;
  motiondb::MetricWeights learned;
  double checksum = 0;
  for (int r = 0; r < reps; ++r) {
    double t0 = mb::thread_cpu_seconds();
    learned = mb::take_or_die(motiondb::learn_metric(z, triplets, options), "learn_metric");
    solve_best = std::min(solve_best, mb::thread_cpu_seconds() - t0);
    // The floor of a pass: every triplet's delta and its margin under the weights, once.
    const Eigen::MatrixXd columns = z.transpose();
    t0 = mb::thread_cpu_seconds();
    Eigen::VectorXd delta(z.cols());
    for (const motiondb::Triplet& t : triplets) {
      const auto f = columns.col(t.f), g = columns.col(t.g), ref = columns.col(t.r);
      delta = (f - g).cwiseProduct(2.0 * ref - f - g);
      checksum += learned.weights.dot(delta) * 1e-30;
    }
    pass_floor = std::min(pass_floor, mb::thread_cpu_seconds() - t0);
  }
  const int passes = std::max(1, learned.report.iterations);
  std::printf(
      "\nMetric solver: phase of %zu rows x %ld dims, %zu target-neighbour triplets (k %d), "
      "C %g, tolerance %g, best of %d (checksum %.3g)\n",
      biggest->size(), static_cast<long>(z.cols()), triplets.size(), k, c, options.tolerance, reps,
      checksum);
  std::printf("%-44s %10s %14s\n", "run", "seconds", "solver pass / this");
  std::printf("%-44s %10.3f %13s\n", "learn_metric, whole solve", solve_best, "");
  std::printf("  passes %d, converged %d, weight error bound %.3g, violated %lld\n", passes,
              learned.report.converged ? 1 : 0, learned.report.weight_error_bound,
              static_cast<long long>(learned.report.violated));
  std::printf("%-44s %10.4f %13.2fx\n", "one solver pass (solve / passes)", solve_best / passes,
              1.0);
  std::printf("%-44s %10.4f %13.2fx\n", "every delta and margin once (pass floor)", pass_floor,
              solve_best / passes / pass_floor);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string store_path = mb::arg_value(argc, argv, "--store", "");
  if (store_path.empty()) {
    std::fprintf(stderr,
                 "usage: motiondb_bench_learn --store SRC.db [--rows N] [--hidden H] [--reps N] "
                 "[--extended] [--metric-c C] [--metric-k K]\n");
    return 2;
  }
  const long long n = std::stoll(mb::arg_value(argc, argv, "--rows", "20000"));
  const int hidden = std::stoi(mb::arg_value(argc, argv, "--hidden", "750"));
  const int reps = std::stoi(mb::arg_value(argc, argv, "--reps", "3"));
  const double c = std::stod(mb::arg_value(argc, argv, "--metric-c", "0.01"));
  const int k = std::stoi(mb::arg_value(argc, argv, "--metric-k", "3"));
  Eigen::setNbThreads(1);
  const Rows rows = load_rows(store_path, mb::has_flag(argc, argv, "--extended"));
  rbm_epoch(rows, n, hidden, reps);
  metric_solver(mb::has_flag(argc, argv, "--extended") ? rows : load_rows(store_path, true), c, k,
                reps);
  return 0;
}
