// motiondb_bench_learn: one RBM epoch (Rbm::train, epochs = 1, the pipeline's options: 750 hidden
// units, batch 32, CD-1, sampled hidden states) against plain Eigen GEMMs of the same FLOPs, in
// one run.
//
//   motiondb_bench_learn --store SRC.db [--rows 20000] [--hidden 750] [--reps 3]
//
// Rows: the raw 69 features of SRC.db's five-phase segments, replicated with 5% jitter to
// --rows. FLOPs of one CD-1 update of a batch of b rows with V visible and H hidden units: five
// matrix products of 2 b V H each (v0 W, h W^T, v1 W, v0^T h0, v1^T h1), so 10 n V H per epoch of
// n rows. The references do exactly those products in double precision, with nothing else:
//  - "same shapes": the five products per 32-row batch, over the epoch (what CD-1 must do);
//  - "one big GEMM": (n x V) * (V x H) five times (the machine's best case for those FLOPs).
// Times are thread CPU time (the machine is shared; wall time there is mostly waiting), one
// thread; the table reports the best of --reps.
#include <Eigen/Core>
#include <algorithm>
#include <cstdio>
#include <string>

#include "bench_util.h"
#include "motiondb/model.h"
#include "motiondb/rbm.h"
#include "motiondb/store.h"

namespace mb = motiondb::bench;

int main(int argc, char** argv) {
  const std::string store_path = mb::arg_value(argc, argv, "--store", "");
  if (store_path.empty()) {
    std::fprintf(stderr,
                 "usage: motiondb_bench_learn --store SRC.db [--rows N] [--hidden H] "
                 "[--reps N]\n");
    return 2;
  }
  const long long n = std::stoll(mb::arg_value(argc, argv, "--rows", "20000"));
  const int hidden = std::stoi(mb::arg_value(argc, argv, "--hidden", "750"));
  const int reps = std::stoi(mb::arg_value(argc, argv, "--reps", "3"));
  Eigen::setNbThreads(1);

  Eigen::MatrixXd raw;
  {
    const motiondb::Store store = mb::take_or_die(
        motiondb::Store::open(store_path, motiondb::StoreOptions{false, true, 5000}), "open");
    const auto segments =
        mb::take_or_die(store.list_segments(motiondb::Scheme::kFivePhase), "segments");
    raw.resize(static_cast<Eigen::Index>(segments.size()), motiondb::kNumFeatures);
    for (std::size_t i = 0; i < segments.size(); ++i) {
      raw.row(static_cast<Eigen::Index>(i)) = segments[i].features.transpose();
    }
  }
  Eigen::MatrixXd data = mb::replicate_with_jitter(raw, n, 0.05, 3);
  // Standardized, as Rbm::train sees it, so that the references' products stay finite.
  const Eigen::RowVectorXd mean = data.colwise().mean();
  const Eigen::RowVectorXd sd =
      ((data.rowwise() - mean).array().square().colwise().mean().sqrt() + 1e-12).matrix();
  const Eigen::MatrixXd standardized =
      ((data.rowwise() - mean).array().rowwise() / sd.array()).matrix();
  const Eigen::Index v = data.cols();
  const int batch = motiondb::pipeline_rbm_options().batch_size;
  const double flops = 10.0 * static_cast<double>(n) * static_cast<double>(v) * hidden;

  double rbm_best = 1e30, shapes_best = 1e30, big_best = 1e30;
  double checksum = 0;
  for (int r = 0; r < reps; ++r) {
    motiondb::RbmOptions options = motiondb::pipeline_rbm_options();
    options.hidden = hidden;
    options.epochs = 1;
    double t0 = mb::thread_cpu_seconds();
    const motiondb::Rbm rbm = mb::take_or_die(motiondb::Rbm::train(data, options), "train");
    rbm_best = std::min(rbm_best, mb::thread_cpu_seconds() - t0);
    checksum += rbm.reconstruction_errors().front();

    // Same shapes: the five products of CD-1 per batch.
    Eigen::MatrixXd w = Eigen::MatrixXd::Random(v, hidden) * 0.01;
    Eigen::MatrixXd h0(batch, hidden), recon(batch, v), h1(batch, hidden), grad(v, hidden);
    t0 = mb::thread_cpu_seconds();
    for (Eigen::Index b = 0; b < n; b += batch) {
      const Eigen::Index m = std::min<Eigen::Index>(batch, n - b);
      const auto v0 = standardized.middleRows(b, m);
      h0.topRows(m).noalias() = v0 * w;
      recon.topRows(m).noalias() = h0.topRows(m) * w.transpose();
      h1.topRows(m).noalias() = recon.topRows(m) * w;
      grad.noalias() = v0.transpose() * h0.topRows(m);
      grad.noalias() -= recon.topRows(m).transpose() * h1.topRows(m);
      checksum += grad(0, 0) * 1e-30;  // keeps the products observable; w stays fixed
    }
    shapes_best = std::min(shapes_best, mb::thread_cpu_seconds() - t0);

    // One big GEMM, five times.
    Eigen::MatrixXd out(n, hidden);
    t0 = mb::thread_cpu_seconds();
    for (int i = 0; i < 5; ++i) {
      out.noalias() = standardized * w;
      w(0, 0) += out(0, 0) * 1e-30;
    }
    big_best = std::min(big_best, mb::thread_cpu_seconds() - t0);
    checksum += out(n - 1, hidden - 1);
  }
  std::printf(
      "\nRBM training: one epoch, %lld rows x %ld visible, %d hidden, batch %d, CD-1, "
      "%.2f GFLOP of products, best of %d (checksum %.3g)\n",
      n, static_cast<long>(v), hidden, batch, flops / 1e9, reps, checksum);
  std::printf("%-40s %10s %10s %14s\n", "run", "seconds", "GFLOP/s", "RBM vs this");
  const struct {
    const char* name;
    double seconds;
  } rows[] = {{"motiondb Rbm::train (1 epoch)", rbm_best},
              {"Eigen GEMMs, same shapes (batch 32)", shapes_best},
              {"Eigen GEMM, one (n x V)(V x H) x 5", big_best}};
  for (const auto& row : rows) {
    std::printf("%-40s %10.3f %10.2f %13.2fx\n", row.name, row.seconds, flops / row.seconds / 1e9,
                row.seconds / rbm_best);
  }
  std::printf(
      "('RBM vs this' = this time / RBM time: 1 means the RBM epoch costs only its "
      "products; thread CPU time, 1 thread)\n");
  return 0;
}
