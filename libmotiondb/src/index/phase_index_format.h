// Private to libmotiondb: the layout of a .mdbidx header file (doc/index_format.md is normative)
// and the digests its fields are derived from. The builder, the loader and the saver share it;
// read_index_header() and check_index_identity() (phase_index.h), which the fuzz target and
// `motiondb verify` call, are defined in phase_index_format.cc and need nothing else.
#ifndef MOTIONDB_SRC_PHASE_INDEX_FORMAT_H_
#define MOTIONDB_SRC_PHASE_INDEX_FORMAT_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "motiondb/error.h"
#include "motiondb/phase_index.h"
#include "motiondb/sha256.h"

namespace motiondb::phase_index_detail {

inline constexpr char kMagic[8] = {'M', 'D', 'B', 'I', 'D', 'X', '\r', '\n'};
inline constexpr std::uint32_t kDistanceEuclidean = 1;
inline constexpr std::size_t kPayloadNameBytes = 64;
inline constexpr std::size_t kMaxStemLength = 40;
inline constexpr std::uint64_t kMaxPayloadSize = 1ull << 40;

// Byte offsets of the v1 header fields (doc/index_format.md, "Header").
enum Offset : std::size_t {
  kOffMagic = 0,
  kOffFormatVersion = 8,
  kOffHeaderSize = 12,
  kOffDbSchemaVersion = 16,
  kOffPhase = 20,
  kOffFeatureDim = 24,
  kOffDistance = 28,
  kOffAlgorithm = 32,
  kOffRequestedAlgorithm = 36,
  kOffNumPoints = 40,
  kOffModelId = 48,
  kOffRbmSha = 56,
  kOffMetricSha = 88,
  kOffSegmentsSha = 120,
  kOffSegmentIdsSha = 152,
  kOffPointsSha = 184,
  kOffBuildId = 216,
  kOffPayloadSize = 224,
  kOffPayloadSha = 232,
  kOffPayloadName = 264,
  kOffKdTreeTrees = 328,
  kOffKMeansBranching = 332,
  kOffKMeansIterations = 336,
  kOffSearchChecks = 340,
  kOffTuningQueries = 344,
  kOffTuningK = 348,
  kOffTuningSeed = 352,
  kOffMeasuredRecall = 360,
  kOffExactSeconds = 368,
  kOffApproxSeconds = 376,
  kOffReserved = 384,
  kOffCrcV1 = 388,  // always header_size - 4
};
static_assert(kOffCrcV1 + 4 == kIndexHeaderSizeV1, "v1 layout and kIndexHeaderSizeV1 disagree");

// The v1 header of `info` (kIndexHeaderSizeV1 bytes), little-endian, its CRC-32C last.
std::string encode_header(const IndexHeaderInfo& info);

// A kCorrupt error at `where`.
Error corrupt(std::string_view where, std::string what);

// `v` as 16 lowercase hex digits, most significant first.
std::string hex16(std::uint64_t v);

Sha256Digest digest_of(const void* data, std::size_t size);
// Of the ids and of the points as they lie in memory (little-endian hosts only): the bytes on disk.
Sha256Digest ids_digest(const std::vector<std::int64_t>& ids);
Sha256Digest points_digest(const IndexMatrixView& points);
// build_id: the first 8 bytes (little-endian) of SHA-256(payload_sha256 ‖ points_sha256 ‖
// segment_ids_sha256), so that a payload's name changes whenever its content or data does.
std::uint64_t derive_build_id(const Sha256Digest& payload, const Sha256Digest& points,
                              const Sha256Digest& ids);

// 1..kMaxStemLength of [A-Za-z0-9_.-], not starting with '.'.
bool valid_stem(std::string_view stem);
// "<stem>-<build_id as 16 hex>.flann".
std::string payload_file_name(std::string_view stem, std::uint64_t build_id);

}  // namespace motiondb::phase_index_detail

#endif  // MOTIONDB_SRC_PHASE_INDEX_FORMAT_H_
