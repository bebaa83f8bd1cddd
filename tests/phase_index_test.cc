#include "motiondb/phase_index.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../libmotiondb/src/index/phase_index_format.h"
#include "../libmotiondb/src/util/crc32c.h"
#include "test_util.h"

namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using motiondb::ErrorCode;
using motiondb::IndexAlgorithm;
using motiondb::IndexBuildOptions;
using motiondb::IndexHeaderInfo;
using motiondb::IndexIdentity;
using motiondb::IndexMatrix;
using motiondb::Neighbour;
using motiondb::PhaseIndex;

IndexIdentity test_identity() {
  IndexIdentity id;
  id.db_schema_version = 2;
  id.phase = 2;
  id.model_id = 7;
  id.rbm_sha256 = motiondb::sha256("rbm");
  id.metric_weights_sha256 = motiondb::sha256("weights");
  id.segments_sha256 = motiondb::sha256("segments");
  return id;
}

IndexMatrix uniform_points(int n, int d, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  IndexMatrix p(n, d);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < d; ++c) p(r, c) = u(rng);
  return p;
}

// Points near a low-dimensional manifold, like segment features: `latent`-dimensional Gaussian
// clusters mapped into `dim` dimensions by a fixed random smooth map, plus a little noise.
struct Manifold {
  Eigen::MatrixXf map;      // dim x latent
  Eigen::VectorXf shift;    // dim
  Eigen::MatrixXf centers;  // clusters x latent
  std::uint32_t seed;

  Manifold(int dim, int latent, int clusters, std::uint32_t s) : seed(s) {
    std::mt19937 rng(s);
    std::normal_distribution<float> g(0.0f, 1.0f);
    map.resize(dim, latent);
    shift.resize(dim);
    centers.resize(clusters, latent);
    for (int i = 0; i < map.size(); ++i) map.data()[i] = g(rng) / std::sqrt(float(latent));
    for (int i = 0; i < dim; ++i) shift[i] = g(rng);
    for (int i = 0; i < centers.size(); ++i) centers.data()[i] = 3.0f * g(rng);
  }

  IndexMatrix sample(int n, std::uint32_t sample_seed) const {
    std::mt19937 rng(sample_seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    std::uniform_int_distribution<int> pick(0, int(centers.rows()) - 1);
    IndexMatrix p(n, map.rows());
    Eigen::VectorXf z(map.cols());
    for (int r = 0; r < n; ++r) {
      const int c = pick(rng);
      for (int i = 0; i < z.size(); ++i) z[i] = centers(c, i) + 0.7f * g(rng);
      Eigen::VectorXf x = (map * z + shift).array().tanh();
      for (int i = 0; i < x.size(); ++i) x[i] += 0.01f * g(rng);
      p.row(r) = x.transpose();
    }
    return p;
  }
};

std::vector<std::int64_t> shuffled_ids(int n, std::uint32_t seed) {
  std::vector<std::int64_t> ids(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) ids[static_cast<std::size_t>(i)] = 1000 + 3 * i;
  std::mt19937 rng(seed);
  std::shuffle(ids.begin(), ids.end(), rng);
  return ids;
}

// The brute-force reference: the distance the header documents, every row, sorted by
// (distance, id).
std::vector<Neighbour> brute_force(const IndexMatrix& points, const std::vector<std::int64_t>& ids,
                                   const Eigen::RowVectorXf& q, int k) {
  std::vector<Neighbour> all;
  for (Eigen::Index r = 0; r < points.rows(); ++r) {
    double sum = 0;
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      const double t = static_cast<double>(points(r, i)) - static_cast<double>(q[i]);
      sum += t * t;
    }
    all.push_back({ids[static_cast<std::size_t>(r)], static_cast<float>(std::sqrt(sum))});
  }
  std::sort(all.begin(), all.end(), [](const Neighbour& a, const Neighbour& b) {
    return a.distance != b.distance ? a.distance < b.distance : a.segment_id < b.segment_id;
  });
  if (all.size() > static_cast<std::size_t>(k)) all.resize(static_cast<std::size_t>(k));
  return all;
}

std::string describe(const std::vector<Neighbour>& list) {
  std::ostringstream out;
  for (const auto& n : list) out << n.segment_id << ":" << n.distance << " ";
  return out.str();
}

PhaseIndex build_ok(const IndexMatrix& points, const std::vector<std::int64_t>& ids,
                    const IndexBuildOptions& options = {},
                    const IndexIdentity& identity = test_identity()) {
  auto built = PhaseIndex::build(points, ids, identity, options);
  if (!built.ok()) FAIL(built.error().to_string());
  return std::move(built).value();
}

IndexBuildOptions with_algorithm(IndexAlgorithm algorithm, int checks = 0) {
  IndexBuildOptions o;
  o.algorithm = algorithm;
  o.search_checks = checks;
  return o;
}

std::string read_bytes(const fs::path& path) { return motiondb::test::read_file(path); }

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

double recall_against_exact(const PhaseIndex& index, const IndexMatrix& queries, int k) {
  std::size_t hit = 0, total = 0;
  for (Eigen::Index j = 0; j < queries.rows(); ++j) {
    const auto truth = brute_force(index.points(), index.segment_ids(), queries.row(j), k);
    const auto found = index.search(queries.row(j), k).value();
    const float kth = truth.back().distance;
    std::size_t h = 0;
    for (const auto& f : found) h += f.distance <= kth ? 1 : 0;
    hit += std::min(h, truth.size());
    total += truth.size();
  }
  return double(hit) / double(total);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// CRC-32C

TEST_CASE("crc32c matches the RFC 3720 and check vectors", "[index][crc32c]") {
  using motiondb::crc32c;
  const std::string check = "123456789";
  CHECK(crc32c(check.data(), check.size()) == 0xE3069283u);
  std::string zeros(32, '\0'), ones(32, '\xFF'), up(32, '\0'), down(32, '\0');
  for (int i = 0; i < 32; ++i) {
    up[std::size_t(i)] = char(i);
    down[std::size_t(i)] = char(31 - i);
  }
  CHECK(crc32c(zeros.data(), 32) == 0x8A9136AAu);
  CHECK(crc32c(ones.data(), 32) == 0x62A8AB43u);
  CHECK(crc32c(up.data(), 32) == 0x46DD794Eu);
  CHECK(crc32c(down.data(), 32) == 0x113FDB5Cu);
  CHECK(crc32c(nullptr, 0) == 0u);
  // Chaining: any split gives the CRC of the whole.
  for (std::size_t split = 0; split <= check.size(); ++split) {
    CHECK(crc32c(check.data() + split, check.size() - split, crc32c(check.data(), split)) ==
          0xE3069283u);
  }
}

// ---------------------------------------------------------------------------------------------
// Exact search

TEST_CASE("exact search equals a brute-force scan on random data", "[index][property]") {
  const std::uint32_t seed = GENERATE(range(1u, 13u));
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  const int dims[] = {1, 3, 17, 69, 200};
  const int n = 1 + int(rng() % 3000);
  const int d = dims[rng() % 5];
  INFO("n " << n << " d " << d);
  IndexMatrix points = uniform_points(n, d, seed);
  if (seed % 3 == 0) points.array() += 1000.0f;  // far from the origin: large norms
  const auto ids = shuffled_ids(n, seed);
  const PhaseIndex index = build_ok(points, ids, with_algorithm(IndexAlgorithm::kLinear));
  REQUIRE(index.algorithm() == IndexAlgorithm::kLinear);

  IndexMatrix queries = uniform_points(20, d, seed + 100);
  if (seed % 3 == 0) queries.array() += 1000.0f;
  for (int j = 0; j < 5 && j < n; ++j) queries.row(j) = points.row(j);  // exact hits, distance 0
  const int ks[] = {1, 5, 10, 64, n, n + 3};
  for (int k : ks) {
    const auto batch = index.search_batch(queries, k);
    REQUIRE(batch.ok());
    for (Eigen::Index j = 0; j < queries.rows(); ++j) {
      const auto expected = brute_force(points, ids, queries.row(j), k);
      const auto single = index.search(queries.row(j), k);
      REQUIRE(single.ok());
      INFO("k " << k << " query " << j);
      CHECK(describe(single.value()) == describe(expected));
      CHECK(single.value() == expected);
      CHECK(batch.value()[std::size_t(j)] == expected);
    }
  }
}

TEST_CASE("exact search breaks distance ties by segment id", "[index]") {
  // An integer grid with every point duplicated: many exactly equal distances.
  IndexMatrix points(2 * 125, 3);
  int r = 0;
  for (int copy = 0; copy < 2; ++copy)
    for (int x = 0; x < 5; ++x)
      for (int y = 0; y < 5; ++y)
        for (int z = 0; z < 5; ++z) points.row(r++) << float(x), float(y), float(z);
  const auto ids = shuffled_ids(int(points.rows()), 5);
  const PhaseIndex index = build_ok(points, ids, with_algorithm(IndexAlgorithm::kLinear));
  for (int j = 0; j < 30; ++j) {
    const Eigen::RowVectorXf q = points.row((j * 37) % points.rows());
    const auto found = index.search(q, 40).value();
    CHECK(found == brute_force(points, ids, q, 40));
    REQUIRE(found.size() == 40);
    CHECK(found[0].distance == 0.0f);
    CHECK(found[1].distance == 0.0f);  // the duplicate
    for (std::size_t i = 1; i < found.size(); ++i) {
      INFO(describe(found));
      CHECK((found[i - 1].distance < found[i].distance ||
             (found[i - 1].distance == found[i].distance &&
              found[i - 1].segment_id < found[i].segment_id)));
    }
  }
}

TEST_CASE("search handles k beyond the size, k = 0 and bad queries", "[index]") {
  const IndexMatrix points = uniform_points(30, 4, 3);
  const auto ids = shuffled_ids(30, 3);
  const auto algorithm =
      GENERATE(IndexAlgorithm::kLinear, IndexAlgorithm::kKdTree, IndexAlgorithm::kKMeans);
  IndexBuildOptions options = with_algorithm(algorithm, 64);
  options.kmeans_branching = 4;
  const PhaseIndex index = build_ok(points, ids, options);
  REQUIRE(index.algorithm() == algorithm);
  const Eigen::RowVectorXf q = uniform_points(1, 4, 9).row(0);

  const auto all = index.search(q, 1000);
  REQUIRE(all.ok());
  CHECK(all.value() == brute_force(points, ids, q, 30));
  CHECK(all.value().size() == 30);
  CHECK(index.search(q, 0).value().empty());

  const auto negative = index.search(q, -1);
  REQUIRE_FALSE(negative.ok());
  CHECK(negative.error().code() == ErrorCode::kInvalidInput);
  const auto wrong_dim = index.search(Eigen::RowVectorXf::Zero(5), 3);
  REQUIRE_FALSE(wrong_dim.ok());
  CHECK(wrong_dim.error().code() == ErrorCode::kInvalidInput);
  CHECK_THAT(wrong_dim.error().what(), Contains("5 values"));
  Eigen::RowVectorXf nan = q;
  nan[2] = std::nanf("");
  const auto bad = index.search(nan, 3);
  REQUIRE_FALSE(bad.ok());
  CHECK_THAT(bad.error().what(), Contains("NaN"));
  CHECK(index.search_batch(IndexMatrix(0, 4), 3).value().empty());
}

TEST_CASE("build rejects bad points, ids, identities and options", "[index]") {
  const IndexMatrix points = uniform_points(10, 3, 1);
  const auto ids = shuffled_ids(10, 1);
  const auto fails = [](const IndexMatrix& p, const std::vector<std::int64_t>& i,
                        const IndexIdentity& id, const IndexBuildOptions& o,
                        const std::string& message) {
    const auto built = PhaseIndex::build(p, i, id, o);
    REQUIRE_FALSE(built.ok());
    CHECK(built.error().code() == ErrorCode::kInvalidInput);
    CHECK_THAT(built.error().what(), Contains(message));
  };
  fails(IndexMatrix(0, 3), {}, test_identity(), {}, "no points");
  fails(points, std::vector<std::int64_t>(9, 1), test_identity(), {}, "9 segment ids");
  auto dup = ids;
  dup[4] = dup[7];
  fails(points, dup, test_identity(), {}, "appears twice");
  IndexMatrix nan = points;
  nan(3, 1) = std::numeric_limits<float>::infinity();
  fails(nan, ids, test_identity(), {}, "NaN or infinite");
  IndexIdentity phase0 = test_identity();
  phase0.phase = 0;
  fails(points, ids, phase0, {}, "phase 0");
  phase0.phase = 8;
  fails(points, ids, phase0, {}, "phase 8");
  IndexBuildOptions o;
  o.kdtree_trees = 0;
  fails(points, ids, test_identity(), o, "kdtree_trees");
  o = {};
  o.target_recall = 1.5;
  fails(points, ids, test_identity(), o, "target_recall");
  o = {};
  o.kmeans_branching = 1;
  fails(points, ids, test_identity(), o, "kmeans_branching");
  o = {};
  o.search_checks = -2;
  fails(points, ids, test_identity(), o, "search_checks");
}

TEST_CASE("a moved index still answers", "[index]") {
  const IndexMatrix points = uniform_points(200, 6, 4);
  const auto ids = shuffled_ids(200, 4);
  PhaseIndex a = build_ok(points, ids, with_algorithm(IndexAlgorithm::kKdTree, 32));
  const Eigen::RowVectorXf q = points.row(17);
  const auto before = a.search(q, 5).value();
  PhaseIndex b = std::move(a);
  CHECK(b.search(q, 5).value() == before);
  CHECK(before.front().segment_id == ids[17]);
}

// ---------------------------------------------------------------------------------------------
// Approximate search and the automatic choice

TEST_CASE("approximate search reaches its measured recall on manifold data", "[index]") {
  const auto algorithm = GENERATE(IndexAlgorithm::kKdTree, IndexAlgorithm::kKMeans);
  INFO(motiondb::index_algorithm_name(algorithm));
  const Manifold manifold(/*dim=*/40, /*latent=*/4, /*clusters=*/12, /*seed=*/21);
  const IndexMatrix points = manifold.sample(8000, 1);
  const auto ids = shuffled_ids(8000, 2);
  IndexBuildOptions options = with_algorithm(algorithm);
  options.target_recall = 0.95;
  const PhaseIndex index = build_ok(points, ids, options);
  const IndexHeaderInfo& info = index.info();
  REQUIRE(info.algorithm == algorithm);
  CHECK(info.tuning_queries == 200);
  CHECK(info.tuning_k == 10);
  CHECK(info.search_checks >= 16);
  CHECK(info.measured_recall >= 0.95);
  CHECK_FALSE(index.tuning_trials().empty());
  // Fresh queries from the same distribution: the stated recall holds (sampling slack 0.03).
  const IndexMatrix queries = manifold.sample(300, 99);
  const double recall = recall_against_exact(index, queries, 10);
  INFO("measured " << info.measured_recall << " fresh " << recall << " checks "
                   << info.search_checks);
  CHECK(recall >= info.measured_recall - 0.03);
}

TEST_CASE("kAuto is exact below exact_below and measures above it", "[index]") {
  const Manifold manifold(/*dim=*/20, /*latent=*/3, /*clusters=*/8, /*seed=*/5);
  const IndexMatrix points = manifold.sample(6000, 3);
  const auto ids = shuffled_ids(6000, 3);

  const PhaseIndex small = build_ok(points, ids);  // default exact_below 10000
  CHECK(small.algorithm() == IndexAlgorithm::kLinear);
  CHECK(small.info().requested_algorithm == IndexAlgorithm::kAuto);
  CHECK(small.info().tuning_queries == 0);
  CHECK(small.tuning_trials().empty());
  CHECK(small.info().payload_size == 0);

  IndexBuildOptions options;
  options.exact_below = 1000;
  const PhaseIndex measured = build_ok(points, ids, options);
  const IndexHeaderInfo& info = measured.info();
  CHECK(info.tuning_queries == 200);
  CHECK(info.exact_seconds_per_query > 0);
  bool tried_kdtree = false, tried_kmeans = false;
  for (const auto& t : measured.tuning_trials()) {
    tried_kdtree |= t.algorithm == IndexAlgorithm::kKdTree;
    tried_kmeans |= t.algorithm == IndexAlgorithm::kKMeans;
    CHECK(t.recall >= 0);
    CHECK(t.recall <= 1);
  }
  // k-d forests are tried first; k-means only when the forest did not qualify.
  bool kdtree_qualified = false;
  for (const auto& t : measured.tuning_trials()) {
    kdtree_qualified |= t.algorithm == IndexAlgorithm::kKdTree &&
                        t.recall >= options.target_recall &&
                        t.exact_seconds_per_query >= options.min_speedup * t.seconds_per_query;
  }
  CHECK(tried_kdtree);
  CHECK(tried_kmeans == !kdtree_qualified);
  if (info.algorithm == IndexAlgorithm::kLinear) {
    // Nothing qualified: every trial missed the target recall or the speed-up.
    for (const auto& t : measured.tuning_trials()) {
      CHECK((t.recall < options.target_recall ||
             t.exact_seconds_per_query < options.min_speedup * t.seconds_per_query));
    }
  } else {
    CHECK(info.measured_recall >= options.target_recall);
    CHECK(info.exact_seconds_per_query >= options.min_speedup * info.approx_seconds_per_query);
  }
}

TEST_CASE("kAuto at compare_structures_above measures both structures and keeps the faster",
          "[index]") {
  const Manifold manifold(/*dim=*/20, /*latent=*/3, /*clusters=*/8, /*seed=*/5);
  const IndexMatrix points = manifold.sample(6000, 3);
  const auto ids = shuffled_ids(6000, 3);
  IndexBuildOptions options;
  options.exact_below = 1000;
  options.compare_structures_above = 5000;  // 6000 points: compare both
  const PhaseIndex measured = build_ok(points, ids, options);
  bool tried_kdtree = false, tried_kmeans = false;
  double best_qualified_speedup = 0;
  for (const auto& t : measured.tuning_trials()) {
    tried_kdtree |= t.algorithm == IndexAlgorithm::kKdTree;
    tried_kmeans |= t.algorithm == IndexAlgorithm::kKMeans;
    if (t.recall >= options.target_recall) {
      best_qualified_speedup =
          std::max(best_qualified_speedup, t.exact_seconds_per_query / t.seconds_per_query);
    }
  }
  CHECK(tried_kdtree);
  CHECK(tried_kmeans);
  const IndexHeaderInfo& info = measured.info();
  if (best_qualified_speedup >= options.min_speedup) {
    REQUIRE(info.algorithm != IndexAlgorithm::kLinear);
    CHECK(info.exact_seconds_per_query / info.approx_seconds_per_query ==
          Approx(best_qualified_speedup));
  } else {
    CHECK(info.algorithm == IndexAlgorithm::kLinear);
  }
}

// ---------------------------------------------------------------------------------------------
// Save and load

TEST_CASE("save + load returns identical results", "[index]") {
  const auto algorithm =
      GENERATE(IndexAlgorithm::kLinear, IndexAlgorithm::kKdTree, IndexAlgorithm::kKMeans);
  INFO(motiondb::index_algorithm_name(algorithm));
  const Manifold manifold(/*dim=*/12, /*latent=*/3, /*clusters=*/6, /*seed=*/8);
  const IndexMatrix points = manifold.sample(3000, 4);
  const auto ids = shuffled_ids(3000, 4);
  IndexBuildOptions options = with_algorithm(algorithm, 32);  // few checks: visibly approximate
  options.kmeans_branching = 16;
  const PhaseIndex built = build_ok(points, ids, options);
  const fs::path dir = motiondb::test::temp_dir("index_roundtrip");
  REQUIRE(built.info().payload_name.empty());
  REQUIRE(built.save(dir, "phase_2").ok());

  const auto loaded = PhaseIndex::load(dir / "phase_2.mdbidx", test_identity(), "gestures.db");
  REQUIRE(loaded.ok());
  const PhaseIndex& index = loaded.value();
  CHECK(index.algorithm() == algorithm);
  CHECK(index.segment_ids() == ids);
  CHECK(index.points() == points);
  CHECK(index.info().build_id == built.info().build_id);
  CHECK(index.info().search_checks == built.info().search_checks);
  CHECK(index.info().measured_recall == built.info().measured_recall);
  CHECK(index.info().payload_name == built.info().payload_name);  // save() recorded it
  CHECK(index.info().header_crc32c == built.info().header_crc32c);
  if (algorithm != IndexAlgorithm::kLinear) {
    CHECK(index.info().payload_name == "phase_2-" + [&] {
      std::ostringstream h;
      h << std::hex << std::setw(16) << std::setfill('0') << built.info().build_id;
      return h.str();
    }() + ".flann");
    CHECK(fs::exists(dir / index.info().payload_name));
  }
  const IndexMatrix queries = manifold.sample(200, 77);
  const auto a = built.search_batch(queries, 10).value();
  const auto b = index.search_batch(queries, 10).value();
  for (std::size_t j = 0; j < a.size(); ++j) {
    INFO("query " << j);
    CHECK(a[j] == b[j]);
  }
  // Saving the loaded index reproduces the same files byte for byte; no temporaries remain.
  const fs::path again = motiondb::test::temp_dir("index_resave");
  REQUIRE(index.save(again, "phase_2").ok());
  CHECK(read_bytes(again / "phase_2.mdbidx") == read_bytes(dir / "phase_2.mdbidx"));
  for (const auto& entry : fs::directory_iterator(again)) {
    CHECK_FALSE(entry.path().extension() == ".tmp");
  }
}

TEST_CASE("an exact index is byte-for-byte reproducible", "[index]") {
  const IndexMatrix points = uniform_points(500, 9, 12);
  const auto ids = shuffled_ids(500, 12);
  const fs::path a = motiondb::test::temp_dir("index_repro_a");
  const fs::path b = motiondb::test::temp_dir("index_repro_b");
  REQUIRE(build_ok(points, ids).save(a, "phase_2").ok());
  REQUIRE(build_ok(points, ids).save(b, "phase_2").ok());
  CHECK(read_bytes(a / "phase_2.mdbidx") == read_bytes(b / "phase_2.mdbidx"));
  CHECK(std::distance(fs::directory_iterator(a), fs::directory_iterator()) == 1);
}

TEST_CASE("save replaces old payloads only after the new header is in place", "[index]") {
  const fs::path dir = motiondb::test::temp_dir("index_replace");
  const auto ids = shuffled_ids(300, 1);
  const PhaseIndex first =
      build_ok(uniform_points(300, 5, 1), ids, with_algorithm(IndexAlgorithm::kKdTree, 64));
  const PhaseIndex second =
      build_ok(uniform_points(300, 5, 2), ids, with_algorithm(IndexAlgorithm::kKdTree, 64));
  REQUIRE(first.save(dir, "phase_2").ok());
  REQUIRE(first.save(dir, "phase_20").ok());  // another stem sharing the prefix: untouched
  const std::string first_payload = "phase_2-" + [&] {
    std::ostringstream h;
    h << std::hex << std::setw(16) << std::setfill('0') << first.info().build_id;
    return h.str();
  }() + ".flann";
  REQUIRE(fs::exists(dir / first_payload));
  REQUIRE(second.save(dir, "phase_2").ok());
  const auto loaded = PhaseIndex::load(dir / "phase_2.mdbidx", test_identity());
  REQUIRE(loaded.ok());
  CHECK(loaded.value().info().build_id == second.info().build_id);
  CHECK_FALSE(fs::exists(dir / first_payload));
  CHECK(PhaseIndex::load(dir / "phase_20.mdbidx", test_identity()).ok());
  // Switching the stem to an exact index removes its payloads too.
  REQUIRE(build_ok(uniform_points(300, 5, 2), ids).save(dir, "phase_2").ok());
  int payloads = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    payloads += entry.path().filename().string().rfind("phase_2-", 0) == 0 ? 1 : 0;
  }
  CHECK(payloads == 0);
}

TEST_CASE("save refuses bad stems and unwritable directories", "[index]") {
  const PhaseIndex index = build_ok(uniform_points(20, 2, 1), shuffled_ids(20, 1));
  const fs::path dir = motiondb::test::temp_dir("index_badsave");
  for (const char* stem :
       {"", ".hidden", "a/b", "phase 2", "x1234567890123456789012345678901234567890"}) {
    const auto saved = index.save(dir, stem);
    REQUIRE_FALSE(saved.ok());
    CHECK(saved.error().code() == ErrorCode::kInvalidInput);
  }
  write_bytes(dir / "file", "not a directory");
  const auto saved = index.save(dir / "file" / "sub", "phase_2");
  REQUIRE_FALSE(saved.ok());
  CHECK(saved.error().code() == ErrorCode::kIoError);
}

// ---------------------------------------------------------------------------------------------
// Corruption, staleness, missing files

namespace {

struct SavedPair {
  fs::path dir, header, payload;
  std::string header_bytes, payload_bytes;
  IndexHeaderInfo info;
};

// The files of `index` saved as "phase_2" into a fresh folder, with their bytes.
SavedPair save_pair(const std::string& name, const PhaseIndex& index) {
  SavedPair s;
  s.dir = motiondb::test::temp_dir(name);
  REQUIRE(index.save(s.dir, "phase_2").ok());
  s.header = s.dir / "phase_2.mdbidx";
  s.header_bytes = read_bytes(s.header);
  const auto info = motiondb::read_index_header(s.header_bytes, "x");
  REQUIRE(info.ok());
  s.info = info.value();
  if (!s.info.payload_name.empty()) {
    s.payload = s.dir / s.info.payload_name;
    s.payload_bytes = read_bytes(s.payload);
  }
  return s;
}

SavedPair save_small(const std::string& name, IndexAlgorithm algorithm, std::uint32_t seed = 1) {
  return save_pair(name, build_ok(uniform_points(40, 5, seed), shuffled_ids(40, seed),
                                  with_algorithm(algorithm, 32)));
}

motiondb::Result<PhaseIndex> load_it(const SavedPair& s) {
  return PhaseIndex::load(s.header, test_identity(), "gestures.db");
}

}  // namespace

TEST_CASE("every changed header byte is detected with a specific message", "[index][corrupt]") {
  const auto algorithm = GENERATE(IndexAlgorithm::kLinear, IndexAlgorithm::kKdTree);
  const SavedPair s = save_small("index_flip", algorithm);
  REQUIRE(load_it(s).ok());
  const std::size_t header_size = s.info.header_size;
  for (std::size_t i = 0; i < header_size; ++i) {
    for (const unsigned char mask :
         {static_cast<unsigned char>(0x01), static_cast<unsigned char>(0xFF)}) {
      std::string bytes = s.header_bytes;
      bytes[i] = char(bytes[i] ^ mask);
      write_bytes(s.header, bytes);
      const auto loaded = load_it(s);
      INFO("byte " << i << " mask " << int(mask));
      REQUIRE_FALSE(loaded.ok());
      const auto& e = loaded.error();
      INFO(e.to_string());
      CHECK(e.where() == s.header.string());
      if (i < 8) {
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_THAT(e.what(), Contains("bad magic"));
      } else if (i < 12) {
        CHECK((e.code() == ErrorCode::kCorrupt || e.code() == ErrorCode::kUnsupported));
        CHECK_THAT(e.what(), Contains("format version"));
      } else if (i < 16) {
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK((Contains("header size").match(e.what()) || Contains("CRC-32C").match(e.what()) ||
               Contains("shorter than").match(e.what())));
      } else {
        CHECK(e.code() == ErrorCode::kCorrupt);
        CHECK_THAT(e.what(), Contains("header CRC-32C mismatch"));
      }
    }
  }
  // The data sections: ids then points.
  const std::size_t ids_end = header_size + 8 * s.info.num_points;
  for (std::size_t i = header_size; i < s.header_bytes.size(); ++i) {
    std::string bytes = s.header_bytes;
    bytes[i] = char(bytes[i] ^ 0x10);
    write_bytes(s.header, bytes);
    const auto loaded = load_it(s);
    INFO("byte " << i);
    REQUIRE_FALSE(loaded.ok());
    CHECK(loaded.error().code() == ErrorCode::kCorrupt);
    CHECK_THAT(loaded.error().what(),
               Contains(i < ids_end ? "segment ids do not match" : "points do not match"));
  }
  write_bytes(s.header, s.header_bytes);
  CHECK(load_it(s).ok());
}

TEST_CASE("truncation of either file at every 8th byte is detected", "[index][corrupt]") {
  const SavedPair s = save_small("index_truncate", IndexAlgorithm::kKdTree);
  for (std::size_t size = 0; size < s.header_bytes.size(); size += 8) {
    write_bytes(s.header, s.header_bytes.substr(0, size));
    const auto loaded = load_it(s);
    INFO("header truncated to " << size);
    REQUIRE_FALSE(loaded.ok());
    CHECK(loaded.error().code() == ErrorCode::kCorrupt);
    CHECK((Contains("too short").match(loaded.error().what()) ||
           Contains("shorter than its").match(loaded.error().what()) ||
           Contains("truncated or overwritten").match(loaded.error().what())));
  }
  write_bytes(s.header, s.header_bytes + "x");
  CHECK_THAT(load_it(s).error().what(), Contains("truncated or overwritten"));
  write_bytes(s.header, s.header_bytes);

  for (std::size_t size = 0; size < s.payload_bytes.size(); size += 8) {
    write_bytes(s.payload, s.payload_bytes.substr(0, size));
    const auto loaded = load_it(s);
    INFO("payload truncated to " << size);
    REQUIRE_FALSE(loaded.ok());
    CHECK(loaded.error().code() == ErrorCode::kCorrupt);
    CHECK(loaded.error().where() == s.payload.string());
    CHECK_THAT(loaded.error().what(), StartsWith("payload is " + std::to_string(size) + " bytes"));
  }
  for (std::size_t i = 0; i < s.payload_bytes.size(); ++i) {
    std::string bytes = s.payload_bytes;
    bytes[i] = char(bytes[i] ^ 0x04);
    write_bytes(s.payload, bytes);
    const auto loaded = load_it(s);
    INFO("payload byte " << i);
    REQUIRE_FALSE(loaded.ok());
    CHECK_THAT(loaded.error().what(), Contains("SHA-256 differs"));
  }
  write_bytes(s.payload, s.payload_bytes);
  CHECK(load_it(s).ok());
}

TEST_CASE("a missing file or a payload from another build is refused", "[index][corrupt]") {
  const SavedPair a = save_small("index_build_a", IndexAlgorithm::kKdTree, 1);
  const SavedPair b = save_small("index_build_b", IndexAlgorithm::kKdTree, 2);
  REQUIRE(a.info.payload_name != b.info.payload_name);

  fs::remove(a.payload);
  auto loaded = load_it(a);
  REQUIRE_FALSE(loaded.ok());
  CHECK(loaded.error().code() == ErrorCode::kNotFound);
  CHECK(loaded.error().where() == a.payload.string());
  CHECK_THAT(loaded.error().what(), Contains("is missing"));
  CHECK_THAT(loaded.error().what(), Contains("run `motiondb index --db gestures.db`"));

  write_bytes(a.payload, b.payload_bytes);  // another build's payload under this build's name
  loaded = load_it(a);
  REQUIRE_FALSE(loaded.ok());
  CHECK(loaded.error().code() == ErrorCode::kCorrupt);
  CHECK_THAT(loaded.error().what(), Contains("another build"));
  write_bytes(a.payload, a.payload_bytes);

  write_bytes(a.header, b.header_bytes);  // another build's header: its payload is not here
  loaded = load_it(a);
  REQUIRE_FALSE(loaded.ok());
  CHECK(loaded.error().code() == ErrorCode::kNotFound);
  CHECK_THAT(loaded.error().where(), Contains(b.info.payload_name));

  fs::remove(a.header);
  loaded = load_it(a);
  REQUIRE_FALSE(loaded.ok());
  CHECK(loaded.error().code() == ErrorCode::kNotFound);
  CHECK_THAT(loaded.error().what(), Contains("does not exist"));

  fs::create_directory(a.header);  // a directory where the header should be
  CHECK(load_it(a).error().code() == ErrorCode::kIoError);
}

TEST_CASE("an index built for another store or model is stale, naming the field", "[index]") {
  const SavedPair s = save_small("index_stale", IndexAlgorithm::kLinear);
  struct Case {
    const char* field;
    IndexIdentity identity;
    std::string have, want;
  };
  std::vector<Case> cases;
  IndexIdentity id = test_identity();
  id.db_schema_version = 3;
  cases.push_back({"db_schema_version", id, "2", "3"});
  id = test_identity();
  id.phase = 4;
  cases.push_back({"phase", id, "2", "4"});
  id = test_identity();
  id.model_id = -1;
  cases.push_back({"model_id", id, "7", "-1"});
  id = test_identity();
  id.rbm_sha256 = motiondb::sha256("other rbm");
  cases.push_back({"rbm_sha256", id, motiondb::to_hex(test_identity().rbm_sha256),
                   motiondb::to_hex(id.rbm_sha256)});
  id = test_identity();
  id.metric_weights_sha256 = motiondb::sha256("other weights");
  cases.push_back({"metric_weights_sha256", id,
                   motiondb::to_hex(test_identity().metric_weights_sha256),
                   motiondb::to_hex(id.metric_weights_sha256)});
  id = test_identity();
  id.segments_sha256 = {};
  cases.push_back({"segments_sha256", id, motiondb::to_hex(test_identity().segments_sha256),
                   std::string(64, '0')});
  for (const Case& c : cases) {
    INFO(c.field);
    const auto loaded = PhaseIndex::load(s.header, c.identity, "gestures.db");
    REQUIRE_FALSE(loaded.ok());
    CHECK(loaded.error().code() == ErrorCode::kStale);
    CHECK(loaded.error().where() == s.header.string());
    CHECK(loaded.error().what() == std::string("built with ") + c.field + " " + c.have +
                                       ", the store has " + c.want +
                                       "; run `motiondb index --db gestures.db`");
    const auto verified = motiondb::verify_index_files(s.header, c.identity, "gestures.db");
    REQUIRE_FALSE(verified.ok());
    CHECK(verified.error().code() == ErrorCode::kStale);
    CHECK(motiondb::check_index_identity(s.info, c.identity, "x").error().code() ==
          ErrorCode::kStale);
  }
  CHECK(motiondb::check_index_identity(s.info, test_identity(), "x").ok());
}

// ---------------------------------------------------------------------------------------------
// Approximate payloads (issue 24): FLANN's own bytes damaged. `motiondb index` builds approximate
// indices only from 10,000 points a phase, so these force the structure on 2000 points.

namespace {

// A k-d forest or k-means tree over 2000 points near a 3-d manifold in 8-d, saved.
SavedPair save_approximate(const std::string& name, IndexAlgorithm algorithm) {
  const Manifold manifold(8, 3, 6, 11);
  const SavedPair s = save_pair(name, build_ok(manifold.sample(2000, 12), shuffled_ids(2000, 5),
                                               with_algorithm(algorithm, 64)));
  REQUIRE(s.info.algorithm == algorithm);
  REQUIRE(s.payload_bytes.size() > 1000);
  return s;
}

// The kCorrupt error a load of `s` must give, at the payload file, starting with `what`.
void expect_payload_refused(const SavedPair& s, const std::string& what, const std::string& case_) {
  const auto loaded = load_it(s);
  INFO(case_);
  REQUIRE_FALSE(loaded.ok());
  INFO(loaded.error().to_string());
  CHECK(loaded.error().code() == ErrorCode::kCorrupt);
  CHECK(loaded.error().where() == s.payload.string());
  CHECK_THAT(loaded.error().what(), Contains(what));
  const auto verified = motiondb::verify_index_files(s.header, test_identity(), "gestures.db");
  REQUIRE_FALSE(verified.ok());
  CHECK_THAT(verified.error().what(), Contains(what));
}

// Offsets to damage: every byte of FLANN's own header and the first LZ4 block's start, then every
// `stride`-th byte to the end.
std::vector<std::size_t> payload_offsets(std::size_t size, std::size_t stride) {
  std::vector<std::size_t> offsets;
  for (std::size_t i = 0; i < std::min<std::size_t>(size, 256); ++i) offsets.push_back(i);
  for (std::size_t i = 256; i < size; i += stride) offsets.push_back(i);
  offsets.push_back(size - 1);
  return offsets;
}

// The index searched with `queries`: every hit a point of the index at its exact distance, in
// (distance, id) order.
void check_answers(const PhaseIndex& index, const IndexMatrix& queries) {
  for (Eigen::Index q = 0; q < queries.rows(); ++q) {
    const auto found = index.search(queries.row(q), 10);
    REQUIRE(found.ok());
    const auto all = brute_force(index.points(), index.segment_ids(), queries.row(q),
                                 static_cast<int>(index.size()));
    for (std::size_t i = 0; i < found.value().size(); ++i) {
      const Neighbour& n = found.value()[i];
      CHECK(std::find(all.begin(), all.end(), n) != all.end());
      if (i > 0) CHECK(found.value()[i - 1].distance <= n.distance);
    }
  }
}

}  // namespace

TEST_CASE("issue 24: damaged, truncated or extended FLANN payloads are refused by name",
          "[index][corrupt]") {
  const auto algorithm = GENERATE(IndexAlgorithm::kKdTree, IndexAlgorithm::kKMeans);
  INFO(motiondb::index_algorithm_name(algorithm));
  const SavedPair s = save_approximate("approx_damage", algorithm);
  REQUIRE(load_it(s).ok());
  const std::size_t size = s.payload_bytes.size();
  for (const std::size_t i : payload_offsets(size, 61)) {
    for (const unsigned char mask :
         {static_cast<unsigned char>(0x01), static_cast<unsigned char>(0xFF)}) {
      std::string bytes = s.payload_bytes;
      bytes[i] = static_cast<char>(bytes[i] ^ mask);
      write_bytes(s.payload, bytes);
      expect_payload_refused(s, "payload's SHA-256 differs",
                             "byte " + std::to_string(i) + " xor " + std::to_string(mask));
    }
  }
  std::vector<std::size_t> sizes;
  for (std::size_t n = 0; n < std::min<std::size_t>(size, 512); n += 8) sizes.push_back(n);
  for (std::size_t n = 512; n < size; n += 509) sizes.push_back(n);
  sizes.push_back(size - 1);
  for (const std::size_t n : sizes) {
    write_bytes(s.payload, s.payload_bytes.substr(0, n));
    expect_payload_refused(s, "payload is " + std::to_string(n) + " bytes",
                           "truncated to " + std::to_string(n));
  }
  write_bytes(s.payload, s.payload_bytes + std::string(1, '\0'));
  expect_payload_refused(s, "payload is " + std::to_string(size + 1) + " bytes", "one byte more");
  // The other structure's payload under this one's name.
  const SavedPair other = save_approximate("approx_other", algorithm == IndexAlgorithm::kKdTree
                                                               ? IndexAlgorithm::kKMeans
                                                               : IndexAlgorithm::kKdTree);
  write_bytes(s.payload, other.payload_bytes);
  const auto swapped = load_it(s);
  REQUIRE_FALSE(swapped.ok());
  CHECK(swapped.error().code() == ErrorCode::kCorrupt);
  CHECK_THAT(swapped.error().what(), Contains("another build"));

  // Damaged after a load recorded its check: the record no longer vouches, the hash refuses.
  write_bytes(s.payload, s.payload_bytes);
  // Past the timestamp tick of that write: the damage below must move the ctime recorded.
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  motiondb::IndexLoadOptions record;
  record.stable_seconds = 0;
  REQUIRE(PhaseIndex::load(s.header, test_identity(), "gestures.db", record).ok());
  REQUIRE(fs::exists(s.dir / "phase_2.mdbidx.checked"));
  REQUIRE_FALSE(
      PhaseIndex::load(s.header, test_identity(), "gestures.db").value().content_hashed());
  std::string bytes = s.payload_bytes;
  bytes[size / 2] = static_cast<char>(bytes[size / 2] ^ 0x20);
  write_bytes(s.payload, bytes);
  expect_payload_refused(s, "payload's SHA-256 differs", "damaged after a recorded check");
  write_bytes(s.payload, s.payload_bytes);
  CHECK(load_it(s).ok());
}

namespace {

// sizeof(flann::IndexHeaderStruct) on x86-64, the ABI of the golden files: signature[24],
// version[16], two enums, four size_t; the last is the first block's size.
constexpr std::size_t kFlannHeaderBytes = 80;

// The offsets of FLANN's block framing in a payload (flann/util/serialization.h): after its
// header, the first block, then each further block's size (a size_t) and bytes, then a 0 size.
std::vector<std::size_t> flann_size_fields(const std::string& payload) {
  std::vector<std::size_t> fields = {kFlannHeaderBytes - 8};
  std::size_t block = 0;
  std::memcpy(&block, payload.data() + kFlannHeaderBytes - 8, 8);
  std::size_t offset = kFlannHeaderBytes + block;
  for (;;) {
    REQUIRE(offset + 8 <= payload.size());
    fields.push_back(offset);
    std::memcpy(&block, payload.data() + offset, 8);
    offset += 8 + block;
    if (block == 0) break;
  }
  REQUIRE(offset == payload.size());
  return fields;
}

// `payload` behind a header rewritten to match it (size, SHA-256, build id, file name, CRC), as
// someone crafting an index would: only the checks of FLANN's own header and block framing, then
// FLANN's parser, stand between those bytes and a search. The load's outcome: "refused: <what>"
// (kCorrupt, at the payload) or "answered" (then its answers are checked).
std::string load_forged(const SavedPair& s, const std::string& payload,
                        const IndexMatrix& queries) {
  IndexHeaderInfo info = s.info;
  info.payload_size = payload.size();
  info.payload_sha256 = motiondb::sha256(payload);
  info.build_id = motiondb::phase_index_detail::derive_build_id(
      info.payload_sha256, info.points_sha256, info.segment_ids_sha256);
  info.payload_name = motiondb::phase_index_detail::payload_file_name("phase_2", info.build_id);
  for (const auto& entry : fs::directory_iterator(s.dir)) fs::remove(entry.path());
  write_bytes(s.dir / info.payload_name, payload);
  write_bytes(s.header, motiondb::phase_index_detail::encode_header(info) +
                            s.header_bytes.substr(s.info.header_size));
  const auto loaded = load_it(s);
  if (!loaded.ok()) {
    CHECK(loaded.error().code() == ErrorCode::kCorrupt);
    CHECK(loaded.error().where() == (s.dir / info.payload_name).string());
    return "refused: " + loaded.error().what();
  }
  check_answers(loaded.value(), queries);
  return "answered";
}

}  // namespace

// Issue 24: a payload crafted together with its header reaches FLANN, whose LoadArchive throws
// from its destructor (ending the process) when the blocks do not end with their end marker, and
// takes an older signature as another format. FLANN's header and block framing are checked first:
// every change to them is refused by name (or, in bytes nobody reads, answers as before).
TEST_CASE("issue 24: FLANN headers and block framing behind a matching header are checked first",
          "[index][corrupt]") {
  const auto algorithm = GENERATE(IndexAlgorithm::kKdTree, IndexAlgorithm::kKMeans);
  INFO(motiondb::index_algorithm_name(algorithm));
  const SavedPair s = save_approximate("approx_framing", algorithm);
  const IndexMatrix queries = Manifold(8, 3, 6, 11).sample(8, 99);
  REQUIRE(load_forged(s, s.payload_bytes, queries) == "answered");
  const std::vector<std::size_t> fields = flann_size_fields(s.payload_bytes);
  INFO(fields.size() << " block size fields");
  std::vector<std::size_t> offsets;
  for (std::size_t i = 0; i < kFlannHeaderBytes; ++i) offsets.push_back(i);
  for (const std::size_t field : fields) {
    for (std::size_t i = 0; i < 8; ++i) offsets.push_back(field + i);
  }
  int refused = 0;
  for (const std::size_t i : offsets) {
    for (const unsigned char mask :
         {static_cast<unsigned char>(0x01), static_cast<unsigned char>(0xFF)}) {
      std::string bytes = s.payload_bytes;
      bytes[i] = static_cast<char>(bytes[i] ^ mask);
      INFO("byte " << i << " xor " << int(mask));
      const std::string outcome = load_forged(s, bytes, queries);
      INFO(outcome);
      // Only the bytes after the NUL of FLANN's signature and version are read by nobody.
      const bool unread = (i > 16 && i < 24) || (i > 29 && i < 40);
      CHECK((outcome.rfind("refused: ", 0) == 0 || (unread && outcome == "answered")));
      refused += outcome.rfind("refused: ", 0) == 0 ? 1 : 0;
    }
  }
  CHECK(refused >= static_cast<int>(offsets.size()));
  const std::size_t size = s.payload_bytes.size();
  for (std::size_t n = 8; n < size; n += n < 512 ? 8 : 509) {  // 0 bytes: no valid header
    INFO("truncated to " << n);
    CHECK(load_forged(s, s.payload_bytes.substr(0, n), queries).rfind("refused: ", 0) == 0);
  }
  CHECK_THAT(load_forged(s, s.payload_bytes + std::string(8, '\0'), queries),
             Contains("8 bytes after FLANN's end marker"));
  CHECK_THAT(load_forged(s, s.payload_bytes.substr(0, size - 8), queries),
             Contains("do not end with their end marker"));
  std::string older = s.payload_bytes;
  older[13] = '1';
  older[15] = '0';  // "FLANN_INDEX_v1.0": FLANN's other reading path
  CHECK_THAT(load_forged(s, older, queries), Contains("FLANN's signature"));
}

// The same with the compressed bytes themselves changed behind a matching header, each in a child
// process, counting how the loads end. Not in the default suite: FLANN trusts what it decodes (a
// leaf's point index, a vector's size) and some of these end the process (SIGABRT from
// ~LoadArchive, SIGSEGV); the SHA-256 in the header, checked before FLANN sees a byte, is what
// keeps damaged payloads out (doc/reliability.md quotes the counts).
TEST_CASE("FLANN payload content damaged behind a matching header", "[.forged]") {
  const auto algorithm = GENERATE(IndexAlgorithm::kKdTree, IndexAlgorithm::kKMeans);
  const SavedPair s = save_approximate("approx_forged", algorithm);
  const IndexMatrix queries = Manifold(8, 3, 6, 11).sample(8, 99);
  const std::vector<std::size_t> fields = flann_size_fields(s.payload_bytes);
  std::map<std::string, int> outcomes;
  const std::size_t stride = static_cast<std::size_t>(std::max(
      1, std::atoi(std::getenv("MOTIONDB_FORGED_STRIDE") ? std::getenv("MOTIONDB_FORGED_STRIDE")
                                                         : "97")));
  for (std::size_t i = kFlannHeaderBytes; i < s.payload_bytes.size(); i += stride) {
    bool framing = false;
    for (const std::size_t field : fields) framing = framing || (i >= field && i < field + 8);
    if (framing) continue;
    std::string bytes = s.payload_bytes;
    bytes[i] = static_cast<char>(bytes[i] ^ 0x01);
    const pid_t pid = fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      const std::string outcome = load_forged(s, bytes, queries);
      _exit(outcome == "answered" ? 0 : 1);
    }
    int status = 0;
    REQUIRE(waitpid(pid, &status, 0) == pid);
    if (WIFSIGNALED(status)) {
      ++outcomes[std::string("killed by ") + strsignal(WTERMSIG(status))];
    } else {
      ++outcomes[WEXITSTATUS(status) == 0 ? "answered" : "refused"];
    }
  }
  std::string text;
  for (const auto& [outcome, count] : outcomes)
    text += " " + outcome + ": " + std::to_string(count);
  WARN(motiondb::index_algorithm_name(algorithm)
       << " payload of " << s.payload_bytes.size() << " bytes, one byte in " << stride
       << " changed behind a matching header:" << text);
  CHECK(outcomes["refused"] + outcomes["answered"] > 0);
}

TEST_CASE("verify_index_files checks everything but FLANN", "[index]") {
  const SavedPair s = save_small("index_verify", IndexAlgorithm::kKMeans);
  const auto ok = motiondb::verify_index_files(s.header, std::nullopt);
  REQUIRE(ok.ok());
  CHECK(ok.value().build_id == s.info.build_id);
  CHECK(ok.value().algorithm == IndexAlgorithm::kKMeans);
  CHECK(motiondb::verify_index_files(s.header, test_identity()).ok());
  std::string bytes = s.payload_bytes;
  bytes.back() = char(bytes.back() ^ 1);
  write_bytes(s.payload, bytes);
  const auto bad = motiondb::verify_index_files(s.header, std::nullopt);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().code() == ErrorCode::kCorrupt);
}

TEST_CASE("read_index_header parses what save wrote and survives garbage", "[index][corrupt]") {
  const SavedPair s = save_small("index_parse", IndexAlgorithm::kKdTree);
  const auto info = motiondb::read_index_header(s.header_bytes, "phase_2.mdbidx");
  REQUIRE(info.ok());
  const IndexHeaderInfo& h = info.value();
  CHECK(h.format_version == motiondb::kIndexFormatVersion);
  CHECK(h.header_size == motiondb::kIndexHeaderSizeV1);
  CHECK(h.num_points == 40);
  CHECK(h.feature_dim == 5);
  CHECK(h.identity.phase == 2);
  CHECK(h.identity.model_id == 7);
  CHECK(h.identity.rbm_sha256 == test_identity().rbm_sha256);
  CHECK(h.algorithm == IndexAlgorithm::kKdTree);
  CHECK(h.requested_algorithm == IndexAlgorithm::kKdTree);
  CHECK(h.kdtree_trees == 4);
  CHECK(h.search_checks == 32);
  CHECK(h.payload_size == s.payload_bytes.size());
  CHECK(h.payload_sha256 == motiondb::sha256(s.payload_bytes));
  CHECK(h.file_size() == s.header_bytes.size());
  // Only the header is needed.
  CHECK(motiondb::read_index_header(s.header_bytes.substr(0, h.header_size), "x").ok());
  const auto short_one = motiondb::read_index_header(s.header_bytes.substr(0, 100), "p");
  REQUIRE_FALSE(short_one.ok());
  CHECK(short_one.error().to_string() == "p: file is 100 bytes, shorter than its 392-byte header");

  std::mt19937 rng(7);
  for (int trial = 0; trial < 2000; ++trial) {
    std::string junk(rng() % 600, '\0');
    for (char& c : junk) c = char(rng());
    if (trial % 2 == 0 && junk.size() >= 16) junk.replace(0, 12, s.header_bytes.substr(0, 12));
    CHECK_FALSE(motiondb::read_index_header(junk, "junk").ok());
  }
  // A newer minor version may append header fields; the CRC moves to the end of the header.
  std::string longer = s.header_bytes.substr(0, 388) + std::string(8, '\0');
  longer[12] = char(400 & 0xFF);
  longer[13] = char(400 >> 8);
  const std::uint32_t crc = motiondb::crc32c(longer.data(), longer.size());
  for (int i = 0; i < 4; ++i) longer.push_back(char((crc >> (8 * i)) & 0xFF));
  const auto extended = motiondb::read_index_header(longer, "x");
  REQUIRE(extended.ok());
  CHECK(extended.value().header_size == 400);
  CHECK(extended.value().build_id == h.build_id);
  // A newer major version is refused by name.
  std::string newer = s.header_bytes;
  newer[8] = 2;
  const auto refused = motiondb::read_index_header(newer, "x");
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code() == ErrorCode::kUnsupported);
  CHECK_THAT(refused.error().what(), Contains("format version 2 is newer"));
}

// ---------------------------------------------------------------------------------------------
// Golden v1 files (tests/golden/index_v1/): one exact index and one k-d tree, written once by
// the hidden "[.update-golden]" case below and never regenerated for format v1.

namespace {

// 48 points in 3-d on a twisted curve, ids 500 + 2i: recomputable, so the test knows the data.
IndexMatrix golden_points() {
  IndexMatrix p(48, 3);
  for (int i = 0; i < 48; ++i) {
    const float t = 0.25f * float(i);
    p.row(i) << std::cos(t), std::sin(t), 0.1f * t;
  }
  return p;
}
std::vector<std::int64_t> golden_ids() {
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 48; ++i) ids.push_back(500 + 2 * i);
  return ids;
}
IndexIdentity golden_identity() {
  IndexIdentity id;
  id.db_schema_version = 2;
  id.phase = 2;
  id.model_id = 1;
  id.rbm_sha256 = motiondb::sha256("golden rbm");
  id.metric_weights_sha256 = motiondb::sha256("golden weights");
  return id;
}
fs::path golden_dir() { return motiondb::test::source_dir() / "golden" / "index_v1"; }

}  // namespace

TEST_CASE("golden v1 index files load and answer a known query", "[index][golden]") {
  const Eigen::RowVector3f query(0.9f, 0.45f, 0.05f);
  // query.tsv: stem, then the expected top 5 as "segment_id distance" pairs.
  std::ifstream expected_file(golden_dir() / "query.tsv");
  REQUIRE(expected_file.good());
  std::string line;
  int stems = 0;
  while (std::getline(expected_file, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string stem;
    fields >> stem;
    std::vector<Neighbour> expected;
    Neighbour n;
    while (fields >> n.segment_id >> n.distance) expected.push_back(n);
    INFO(stem);
    motiondb::IndexLoadOptions no_record;  // never write a check record into the source tree
    no_record.record = false;
    const auto loaded = PhaseIndex::load(golden_dir() / (stem + ".mdbidx"), golden_identity(),
                                         "<store>", no_record);
    REQUIRE(loaded.ok());
    const PhaseIndex& index = loaded.value();
    CHECK(index.algorithm() ==
          (stem == "phase_2" ? IndexAlgorithm::kKdTree : IndexAlgorithm::kLinear));
    CHECK(index.info().format_version == 1);
    CHECK(index.points() == golden_points());
    CHECK(index.segment_ids() == golden_ids());
    const auto found = index.search(query, 5).value();
    CHECK(found == brute_force(golden_points(), golden_ids(), query, 5));
    REQUIRE(found.size() == expected.size());
    for (std::size_t i = 0; i < found.size(); ++i) {
      CHECK(found[i].segment_id == expected[i].segment_id);
      CHECK(found[i].distance == Approx(expected[i].distance).margin(1e-5));
    }
    ++stems;
  }
  CHECK(stems == 2);
}

// Hidden, and inert unless MOTIONDB_UPDATE_GOLDEN=1: CTest's discovery also registers hidden cases.
TEST_CASE("write the golden v1 index files", "[.update-golden]") {
  if (std::getenv("MOTIONDB_UPDATE_GOLDEN") == nullptr) {
    WARN("set MOTIONDB_UPDATE_GOLDEN=1 to rewrite tests/golden/index_v1");
    return;
  }
  const fs::path dir = golden_dir();
  fs::create_directories(dir);
  std::ofstream tsv(dir / "query.tsv");
  tsv << "# stem, then the top 5 (segment_id distance) for query (0.9, 0.45, 0.05)\n";
  const Eigen::RowVector3f query(0.9f, 0.45f, 0.05f);
  for (IndexAlgorithm algorithm : {IndexAlgorithm::kLinear, IndexAlgorithm::kKdTree}) {
    const std::string stem = algorithm == IndexAlgorithm::kLinear ? "phase_2_linear" : "phase_2";
    IndexBuildOptions options = with_algorithm(algorithm, 64);
    options.kdtree_trees = 2;
    const PhaseIndex index = build_ok(golden_points(), golden_ids(), options, golden_identity());
    REQUIRE(index.save(dir, stem).ok());
    tsv << stem;
    for (const auto& n : index.search(query, 5).value()) {
      tsv << "\t" << n.segment_id << " " << std::setprecision(9) << n.distance;
    }
    tsv << "\n";
  }
}

// ---------------------------------------------------------------------------------------------
// Measurements for doc/index_format.md. Hidden, and inert unless MOTIONDB_INDEX_BENCH is set:
// "default" for the four shapes below, or "n dim latent ..." triples.

TEST_CASE("measure algorithms on manifold data", "[.index-bench]") {
  struct Shape {
    int n, dim, latent;
  };
  const char* env = std::getenv("MOTIONDB_INDEX_BENCH");
  if (env == nullptr) {
    WARN("set MOTIONDB_INDEX_BENCH=default (or 'n dim latent ...') to run the measurements");
    return;
  }
  std::vector<Shape> shapes = {
      {10000, 69, 6}, {10000, 750, 8}, {100000, 69, 6}, {100000, 750, 8}, {100000, 64, 0}};
  if (std::string(env) != "default") {
    shapes.clear();
    std::istringstream in(env);
    Shape s;
    while (in >> s.n >> s.dim >> s.latent) shapes.push_back(s);
  }
  for (const Shape& shape : shapes) {
    const Manifold manifold(shape.dim, std::max(shape.latent, 1), 20, 3);
    // latent 0: uniform random points (the k-d tree's worst case, BUILD-NOTES.md).
    const IndexMatrix points =
        shape.latent == 0 ? uniform_points(shape.n, shape.dim, 1) : manifold.sample(shape.n, 1);
    const auto ids = shuffled_ids(shape.n, 1);
    std::cout << "n=" << shape.n << " dim=" << shape.dim << " latent=" << shape.latent << "\n";
    PhaseIndex chosen = build_ok(points, ids, with_algorithm(IndexAlgorithm::kLinear));
    for (IndexAlgorithm algorithm :
         {IndexAlgorithm::kAuto, IndexAlgorithm::kKdTree, IndexAlgorithm::kKMeans}) {
      IndexBuildOptions options;
      options.exact_below = 0;
      options.algorithm = algorithm;
      const auto start = std::chrono::steady_clock::now();
      PhaseIndex built = build_ok(points, ids, options);
      const double build =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::cout << " " << motiondb::index_algorithm_name(algorithm) << ": chose "
                << motiondb::index_algorithm_name(built.algorithm()) << " checks "
                << built.info().search_checks << " recall " << built.info().measured_recall
                << " total build " << build << " s\n";
      for (const auto& t : built.tuning_trials()) {
        std::cout << "  " << motiondb::index_algorithm_name(t.algorithm) << " checks " << t.checks
                  << " recall " << t.recall << " us/query " << 1e6 * t.seconds_per_query
                  << " exact us/query " << 1e6 * t.exact_seconds_per_query << " speedup "
                  << t.exact_seconds_per_query / t.seconds_per_query << " build " << t.build_seconds
                  << " s\n";
      }
      if (algorithm == IndexAlgorithm::kAuto) chosen = std::move(built);
    }
    const PhaseIndex& index = chosen;
    // Exact scan: batch vs one query at a time.
    const IndexMatrix queries =
        shape.latent == 0 ? uniform_points(200, shape.dim, 5) : manifold.sample(200, 5);
    IndexBuildOptions exact;
    exact.algorithm = IndexAlgorithm::kLinear;
    const PhaseIndex linear = build_ok(points, ids, exact);
    auto t0 = std::chrono::steady_clock::now();
    (void)linear.search_batch(queries, 10);
    const double batch =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    t0 = std::chrono::steady_clock::now();
    for (Eigen::Index j = 0; j < queries.rows(); ++j) (void)linear.search(queries.row(j), 10);
    const double single =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "  exact batch us/query " << 1e6 * batch / 200 << ", single us/query "
              << 1e6 * single / 200 << "\n";
    const fs::path dir = motiondb::test::temp_dir("index_bench");
    t0 = std::chrono::steady_clock::now();
    REQUIRE(index.save(dir, "phase_1").ok());
    const double save =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    t0 = std::chrono::steady_clock::now();
    const auto loaded = PhaseIndex::load(dir / "phase_1.mdbidx", test_identity());
    const double load =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    REQUIRE(loaded.ok());
    std::cout << "  save " << save << " s, load " << load << " s, payload "
              << index.info().payload_size << " bytes, header file " << index.info().file_size()
              << " bytes\n";
    std::cout.flush();
  }
}
