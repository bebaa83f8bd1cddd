// The .mdbidx header: encode and the pure parser, which checks magic, version, size, CRC-32C and
// every field before anything else reads the file (doc/index_format.md, "Header").
#include "phase_index_format.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "util/byte_codec.h"
#include "util/crc32c.h"

namespace motiondb {
namespace phase_index_detail {
namespace {

using byte_codec::get_f64_at;
using byte_codec::get_u32_at;
using byte_codec::get_u64_at;
using byte_codec::put_f64_at;
using byte_codec::put_u32_at;
using byte_codec::put_u64_at;

void put_digest(std::string* out, std::size_t at, const Sha256Digest& d) {
  byte_codec::put_bytes_at(out, at, d.data(), d.size());
}
Sha256Digest get_digest(std::string_view in, std::size_t at) {
  Sha256Digest d;
  byte_codec::get_bytes_at(in, at, d.data(), d.size());
  return d;
}

bool is_zero(const Sha256Digest& d) {
  return std::all_of(d.begin(), d.end(), [](std::uint8_t b) { return b == 0; });
}

std::string uint_string(std::uint64_t v) { return std::to_string(v); }

}  // namespace

std::string hex16(std::uint64_t v) {
  static const char kDigits[] = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i, v >>= 4) s[i] = kDigits[v & 0xFu];
  return s;
}

Error corrupt(std::string_view where, std::string what) {
  return Error(ErrorCode::kCorrupt, std::string(where), std::move(what));
}

Sha256Digest digest_of(const void* data, std::size_t size) {
  Sha256 hasher;
  hasher.update(data, size);
  return hasher.finish();
}

Sha256Digest ids_digest(const std::vector<std::int64_t>& ids) {
  return digest_of(ids.data(), ids.size() * sizeof(std::int64_t));
}

Sha256Digest points_digest(const IndexMatrixView& points) {
  return digest_of(points.data(), static_cast<std::size_t>(points.size()) * sizeof(float));
}

// build_id: the first 8 bytes (little-endian) of SHA-256(payload_sha256 ‖ points_sha256 ‖
// segment_ids_sha256), so that a payload's name changes whenever its content or data does.
std::uint64_t derive_build_id(const Sha256Digest& payload, const Sha256Digest& points,
                              const Sha256Digest& ids) {
  Sha256 hasher;
  hasher.update(payload.data(), payload.size());
  hasher.update(points.data(), points.size());
  hasher.update(ids.data(), ids.size());
  const Sha256Digest d = hasher.finish();
  return byte_codec::load_le<std::uint64_t>(reinterpret_cast<const char*>(d.data()));
}

bool valid_stem(std::string_view stem) {
  if (stem.empty() || stem.size() > kMaxStemLength || stem.front() == '.') return false;
  return std::all_of(stem.begin(), stem.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
}

std::string payload_file_name(std::string_view stem, std::uint64_t build_id) {
  return std::string(stem) + "-" + hex16(build_id) + kIndexPayloadExtension;
}

std::string encode_header(const IndexHeaderInfo& info) {
  std::string h(kIndexHeaderSizeV1, '\0');
  byte_codec::put_bytes_at(&h, kOffMagic, kMagic, sizeof kMagic);
  put_u32_at(&h, kOffFormatVersion, kIndexFormatVersion);
  put_u32_at(&h, kOffHeaderSize, kIndexHeaderSizeV1);
  put_u32_at(&h, kOffDbSchemaVersion, info.identity.db_schema_version);
  put_u32_at(&h, kOffPhase, info.identity.phase);
  put_u32_at(&h, kOffFeatureDim, info.feature_dim);
  put_u32_at(&h, kOffDistance, kDistanceEuclidean);
  put_u32_at(&h, kOffAlgorithm, static_cast<std::uint32_t>(info.algorithm));
  put_u32_at(&h, kOffRequestedAlgorithm, static_cast<std::uint32_t>(info.requested_algorithm));
  put_u64_at(&h, kOffNumPoints, info.num_points);
  put_u64_at(&h, kOffModelId, static_cast<std::uint64_t>(info.identity.model_id));
  put_digest(&h, kOffRbmSha, info.identity.rbm_sha256);
  put_digest(&h, kOffMetricSha, info.identity.metric_weights_sha256);
  put_digest(&h, kOffSegmentsSha, info.identity.segments_sha256);
  put_digest(&h, kOffSegmentIdsSha, info.segment_ids_sha256);
  put_digest(&h, kOffPointsSha, info.points_sha256);
  put_u64_at(&h, kOffBuildId, info.build_id);
  put_u64_at(&h, kOffPayloadSize, info.payload_size);
  put_digest(&h, kOffPayloadSha, info.payload_sha256);
  byte_codec::put_bytes_at(&h, kOffPayloadName, info.payload_name.data(),
                           std::min(info.payload_name.size(), kPayloadNameBytes - 1));
  put_u32_at(&h, kOffKdTreeTrees, info.kdtree_trees);
  put_u32_at(&h, kOffKMeansBranching, info.kmeans_branching);
  put_u32_at(&h, kOffKMeansIterations, info.kmeans_iterations);
  put_u32_at(&h, kOffSearchChecks, info.search_checks);
  put_u32_at(&h, kOffTuningQueries, info.tuning_queries);
  put_u32_at(&h, kOffTuningK, info.tuning_k);
  put_u64_at(&h, kOffTuningSeed, info.tuning_seed);
  put_f64_at(&h, kOffMeasuredRecall, info.measured_recall);
  put_f64_at(&h, kOffExactSeconds, info.exact_seconds_per_query);
  put_f64_at(&h, kOffApproxSeconds, info.approx_seconds_per_query);
  put_u32_at(&h, kOffReserved, 0);
  put_u32_at(&h, kOffCrcV1, crc32c(h.data(), kOffCrcV1));
  return h;
}

}  // namespace phase_index_detail

using namespace phase_index_detail;  // NOLINT(build/namespaces): this file is that namespace's

namespace {

// Field ranges and consistency, after the CRC matched.
Status check_header_fields(const IndexHeaderInfo& i, std::string_view raw_name,
                           std::string_view where) {
  const auto bad = [where](std::string what) { return corrupt(where, std::move(what)); };
  if (i.identity.phase < 1 || i.identity.phase > 7) {
    return bad("phase " + uint_string(i.identity.phase) + " outside 1..7");
  }
  if (i.feature_dim < 1 || i.feature_dim > kMaxIndexFeatureDim) {
    return bad("feature_dim " + uint_string(i.feature_dim) + " outside 1.." +
               uint_string(kMaxIndexFeatureDim));
  }
  if (i.num_points < 1 || i.num_points > kMaxIndexPoints) {
    return bad("num_points " + uint_string(i.num_points) + " outside 1.." +
               uint_string(kMaxIndexPoints));
  }
  const auto algorithm = static_cast<std::uint32_t>(i.algorithm);
  if (algorithm < 1 || algorithm > 3)
    return bad("algorithm " + uint_string(algorithm) + " unknown");
  if (static_cast<std::uint32_t>(i.requested_algorithm) > 3) {
    return bad("requested_algorithm " +
               uint_string(static_cast<std::uint32_t>(i.requested_algorithm)) + " unknown");
  }
  // The name: NUL-padded, nothing after the first NUL.
  const std::size_t len =
      raw_name.find('\0') == std::string_view::npos ? raw_name.size() : raw_name.find('\0');
  if (len == raw_name.size() || raw_name.find_first_not_of('\0', len) != std::string_view::npos) {
    return bad("payload_name is not NUL-padded");
  }
  const bool linear = i.algorithm == IndexAlgorithm::kLinear;
  if (linear) {
    if (i.payload_size != 0 || !is_zero(i.payload_sha256) || len != 0) {
      return bad("a linear index names a payload");
    }
    if (i.kdtree_trees != 0 || i.kmeans_branching != 0 || i.kmeans_iterations != 0 ||
        i.search_checks != 0) {
      return bad("a linear index has search-structure parameters");
    }
  } else {
    if (i.payload_size == 0 || i.payload_size > kMaxPayloadSize) {
      return bad("payload_size " + uint_string(i.payload_size) + " outside 1.." +
                 uint_string(kMaxPayloadSize));
    }
    const std::string suffix = "-" + hex16(i.build_id) + kIndexPayloadExtension;
    if (len <= suffix.size() ||
        i.payload_name.compare(len - suffix.size(), suffix.size(), suffix) != 0 ||
        !valid_stem(std::string_view(i.payload_name).substr(0, len - suffix.size()))) {
      return bad("payload_name '" + i.payload_name + "' is not '<stem>" + suffix + "'");
    }
    if (i.search_checks < 1 || i.search_checks > (1u << 20)) {
      return bad("search_checks " + uint_string(i.search_checks) + " outside 1..1048576");
    }
    if (i.algorithm == IndexAlgorithm::kKdTree) {
      if (i.kdtree_trees < 1 || i.kdtree_trees > 64 || i.kmeans_branching != 0 ||
          i.kmeans_iterations != 0) {
        return bad("kdtree parameters out of range");
      }
    } else if (i.kdtree_trees != 0 || i.kmeans_branching < 2 || i.kmeans_branching > 1024 ||
               i.kmeans_iterations < 1 || i.kmeans_iterations > 1000) {
      return bad("kmeans parameters out of range");
    }
  }
  if (i.tuning_queries > i.num_points || (i.tuning_queries == 0) != (i.tuning_k == 0) ||
      i.tuning_k > i.num_points) {
    return bad("tuning counts out of range");
  }
  if (!(i.measured_recall >= 0 && i.measured_recall <= 1) ||
      !(i.exact_seconds_per_query >= 0 && std::isfinite(i.exact_seconds_per_query)) ||
      !(i.approx_seconds_per_query >= 0 && std::isfinite(i.approx_seconds_per_query))) {
    return bad("measured recall or timings out of range");
  }
  return {};
}

}  // namespace

Result<IndexHeaderInfo> read_index_header(std::string_view bytes, std::string_view where) {
  if (bytes.size() < 16) {
    return corrupt(
        where, "file is " + uint_string(bytes.size()) + " bytes, too short for an index header");
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    return corrupt(where, "not a motiondb index: bad magic (expected \"MDBIDX\\r\\n\")");
  }
  IndexHeaderInfo info;
  info.format_version = get_u32_at(bytes, kOffFormatVersion);
  if (info.format_version == 0) return corrupt(where, "format version 0 is invalid");
  if (info.format_version > kIndexFormatVersion) {
    return Error(ErrorCode::kUnsupported, std::string(where),
                 "format version " + uint_string(info.format_version) +
                     " is newer than this library (reads " + uint_string(kIndexFormatVersion) +
                     "); upgrade motiondb or rebuild with `motiondb index`");
  }
  // Only version 1 exists; older versions would get their own branch here.
  info.header_size = get_u32_at(bytes, kOffHeaderSize);
  if (info.header_size < kIndexHeaderSizeV1 || info.header_size > kMaxIndexHeaderSize ||
      info.header_size % 8 != 0) {
    return corrupt(where, "header size " + uint_string(info.header_size) +
                              " is invalid (a multiple of 8 in " + uint_string(kIndexHeaderSizeV1) +
                              ".." + uint_string(kMaxIndexHeaderSize) + ")");
  }
  if (bytes.size() < info.header_size) {
    return corrupt(where, "file is " + uint_string(bytes.size()) + " bytes, shorter than its " +
                              uint_string(info.header_size) + "-byte header");
  }
  const std::size_t crc_at = info.header_size - 4;
  info.header_crc32c = get_u32_at(bytes, crc_at);
  const std::uint32_t actual = crc32c(bytes.data(), crc_at);
  if (actual != info.header_crc32c) {
    return corrupt(where, "header CRC-32C mismatch (stored " + hex16(info.header_crc32c).substr(8) +
                              ", computed " + hex16(actual).substr(8) + ")");
  }
  if (get_u32_at(bytes, kOffDistance) != kDistanceEuclidean) {
    return corrupt(where, "distance " + uint_string(get_u32_at(bytes, kOffDistance)) +
                              " unknown (1 = Euclidean)");
  }
  if (get_u32_at(bytes, kOffReserved) != 0) return corrupt(where, "reserved field is not zero");
  info.identity.db_schema_version = get_u32_at(bytes, kOffDbSchemaVersion);
  info.identity.phase = get_u32_at(bytes, kOffPhase);
  info.feature_dim = get_u32_at(bytes, kOffFeatureDim);
  info.algorithm = static_cast<IndexAlgorithm>(get_u32_at(bytes, kOffAlgorithm));
  info.requested_algorithm = static_cast<IndexAlgorithm>(get_u32_at(bytes, kOffRequestedAlgorithm));
  info.num_points = get_u64_at(bytes, kOffNumPoints);
  info.identity.model_id = static_cast<std::int64_t>(get_u64_at(bytes, kOffModelId));
  info.identity.rbm_sha256 = get_digest(bytes, kOffRbmSha);
  info.identity.metric_weights_sha256 = get_digest(bytes, kOffMetricSha);
  info.identity.segments_sha256 = get_digest(bytes, kOffSegmentsSha);
  info.segment_ids_sha256 = get_digest(bytes, kOffSegmentIdsSha);
  info.points_sha256 = get_digest(bytes, kOffPointsSha);
  info.build_id = get_u64_at(bytes, kOffBuildId);
  info.payload_size = get_u64_at(bytes, kOffPayloadSize);
  info.payload_sha256 = get_digest(bytes, kOffPayloadSha);
  const std::string_view raw_name = bytes.substr(kOffPayloadName, kPayloadNameBytes);
  info.payload_name = std::string(raw_name.substr(0, raw_name.find('\0')));
  info.kdtree_trees = get_u32_at(bytes, kOffKdTreeTrees);
  info.kmeans_branching = get_u32_at(bytes, kOffKMeansBranching);
  info.kmeans_iterations = get_u32_at(bytes, kOffKMeansIterations);
  info.search_checks = get_u32_at(bytes, kOffSearchChecks);
  info.tuning_queries = get_u32_at(bytes, kOffTuningQueries);
  info.tuning_k = get_u32_at(bytes, kOffTuningK);
  info.tuning_seed = get_u64_at(bytes, kOffTuningSeed);
  info.measured_recall = get_f64_at(bytes, kOffMeasuredRecall);
  info.exact_seconds_per_query = get_f64_at(bytes, kOffExactSeconds);
  info.approx_seconds_per_query = get_f64_at(bytes, kOffApproxSeconds);
  MOTIONDB_TRY_STATUS(check_header_fields(info, raw_name, where));
  return info;
}

Status check_index_identity(const IndexHeaderInfo& info, const IndexIdentity& expected,
                            std::string_view where, std::string_view store_name) {
  const auto stale = [&](const char* field, const std::string& have, const std::string& want) {
    return Error(ErrorCode::kStale, std::string(where),
                 std::string("built with ") + field + " " + have + ", the store has " + want +
                     "; run `motiondb index --db " + std::string(store_name) + "`");
  };
  const IndexIdentity& got = info.identity;
  if (got.db_schema_version != expected.db_schema_version) {
    return stale("db_schema_version", uint_string(got.db_schema_version),
                 uint_string(expected.db_schema_version));
  }
  if (got.phase != expected.phase) {
    return stale("phase", uint_string(got.phase), uint_string(expected.phase));
  }
  if (got.model_id != expected.model_id) {
    return stale("model_id", std::to_string(got.model_id), std::to_string(expected.model_id));
  }
  if (got.rbm_sha256 != expected.rbm_sha256) {
    return stale("rbm_sha256", to_hex(got.rbm_sha256), to_hex(expected.rbm_sha256));
  }
  if (got.metric_weights_sha256 != expected.metric_weights_sha256) {
    return stale("metric_weights_sha256", to_hex(got.metric_weights_sha256),
                 to_hex(expected.metric_weights_sha256));
  }
  if (got.segments_sha256 != expected.segments_sha256) {
    return stale("segments_sha256", to_hex(got.segments_sha256), to_hex(expected.segments_sha256));
  }
  return {};
}

}  // namespace motiondb
