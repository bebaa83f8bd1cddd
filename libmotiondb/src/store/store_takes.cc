// Store methods for skeletons and takes (schema 1): the skeleton with its joints and hand-rig
// roles (deduplicated by a SHA-256 over its canonical encoding), takes with their channel blobs
// (frames x channels float64, little endian), and the reads that rebuild a Motion from them.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <optional>

#include "motiondb/sha256.h"
#include "motiondb/store.h"
#include "sqlite_statement.h"
#include "store_impl.h"
#include "util/byte_codec.h"

namespace motiondb {
namespace {

using sqlite::Statement;

// --- Encodings --------------------------------------------------------------------------------

// SQLite stores a REAL -0.0 as the integer 0, so the hash sees +0.0 for both.
double canonical_zero(double value) { return value == 0.0 ? 0.0 : value; }

std::string channels_text(const std::vector<ChannelType>& channels) {
  std::string text;
  for (ChannelType type : channels) {
    if (!text.empty()) text += ' ';
    text += channel_name(type);
  }
  return text;
}

std::optional<ChannelType> channel_from_name(std::string_view name) {
  for (int t = 0; t <= static_cast<int>(ChannelType::kZrotation); ++t) {
    const auto type = static_cast<ChannelType>(t);
    if (name == channel_name(type)) return type;
  }
  return std::nullopt;
}

std::vector<std::string> split_words(std::string_view text) {
  std::vector<std::string> words;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && text[i] == ' ') ++i;
    const std::size_t start = i;
    while (i < text.size() && text[i] != ' ') ++i;
    if (i > start) words.emplace_back(text.substr(start, i - start));
  }
  return words;
}

std::vector<std::string> rig_roles(const Skeleton& skeleton, const HandRig& rig) {
  std::vector<std::string> roles;
  roles.reserve(skeleton.joints.size());
  for (int i = 0; i < skeleton.num_joints(); ++i) roles.push_back(rig.role(i));
  return roles;
}

std::string skeleton_hash(const Skeleton& skeleton, const std::vector<std::string>& roles) {
  byte_codec::ByteWriter bytes(std::string("motiondb.skeleton.v1", 21));  // with its NUL
  bytes.f64(canonical_zero(skeleton.metres_per_unit));
  bytes.u32(static_cast<std::uint32_t>(skeleton.joints.size()));
  for (std::size_t i = 0; i < skeleton.joints.size(); ++i) {
    const Joint& joint = skeleton.joints[i];
    bytes.string(joint.name);
    bytes.i32(joint.parent);
    for (int k = 0; k < 3; ++k) bytes.f64(canonical_zero(joint.offset[k]));
    bytes.f64(canonical_zero(joint.axis.w()));
    bytes.f64(canonical_zero(joint.axis.x()));
    bytes.f64(canonical_zero(joint.axis.y()));
    bytes.f64(canonical_zero(joint.axis.z()));
    bytes.string(channels_text(joint.channels));
    bytes.i32(joint.first_channel);
    bytes.u8(joint.end_site ? 1 : 0);
    bytes.string(i < roles.size() ? roles[i] : std::string());
  }
  return to_hex(sha256(bytes.data()));
}

// The channel blob: frame by frame, each value as the 8 little-endian bytes of its IEEE-754 bits.
std::string encode_channels(const ChannelMatrix& channels) {
  std::string bytes(static_cast<std::size_t>(channels.size()) * 8, '\0');
  std::size_t at = 0;
  for (Eigen::Index r = 0; r < channels.rows(); ++r) {
    for (Eigen::Index c = 0; c < channels.cols(); ++c, at += 8) {
      byte_codec::put_f64_at(&bytes, at, channels(r, c));
    }
  }
  return bytes;
}

// On a little-endian host a row-major matrix of doubles already is that blob, byte for byte.
constexpr bool kChannelsAreTheirBlob = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__ &&
                                       ChannelMatrix::IsRowMajor && sizeof(double) == 8 &&
                                       std::numeric_limits<double>::is_iec559;

void decode_channels(std::string_view bytes, ChannelMatrix* channels) {
  std::size_t at = 0;
  for (Eigen::Index r = 0; r < channels->rows(); ++r) {
    for (Eigen::Index c = 0; c < channels->cols(); ++c, at += 8) {
      (*channels)(r, c) = byte_codec::get_f64_at(bytes, at);
    }
  }
}

bool is_hex_digest(std::string_view text) {
  return text.size() == 64 && std::all_of(text.begin(), text.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

constexpr const char* kTakeColumns =
    "id, session_id, source_path, name, sha256, format, skeleton_source, frame_time, frame_count, "
    "gesture, has_fingers, skeleton_id";

TakeRecord read_take_row(const Statement& stmt) {
  TakeRecord take;
  take.id = stmt.column_int64(0);
  take.session_id = stmt.column_int64(1);
  take.source_path = stmt.column_text(2);
  take.name = stmt.column_text(3);
  take.sha256 = stmt.column_text(4);
  take.format = stmt.column_text(5);
  take.skeleton_source = stmt.column_optional_text(6);
  take.frame_time = stmt.column_double(7);
  take.frame_count = stmt.column_int64(8);
  take.gesture = stmt.column_optional_text(9);
  take.has_fingers = stmt.column_int64(10) != 0;
  take.skeleton_id = stmt.column_int64(11);
  return take;
}

}  // namespace

Result<SkeletonId> Store::insert_skeleton(const Skeleton& skeleton, const HandRig& rig) {
  const std::string where = impl_->where("skeleton");
  Status valid = skeleton.validate(skeleton.name);
  if (!valid.ok()) {
    return Error(ErrorCode::kInvalidInput, where,
                 "refusing an invalid skeleton: " + valid.error().to_string());
  }
  const std::vector<std::string> roles = rig_roles(skeleton, rig);
  const std::string hash = skeleton_hash(skeleton, roles);
  MOTIONDB_TRY(Statement find, impl_->prepare("SELECT id FROM skeleton WHERE sha256 = ?", where));
  MOTIONDB_TRY_STATUS(find.bind(1, hash));
  MOTIONDB_TRY(const bool found, find.step());
  if (found) return find.column_int64(0);

  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY(Statement insert,
               impl_->prepare("INSERT INTO skeleton (name, joint_count, channel_count, "
                              "metres_per_unit, has_fingers, sha256) VALUES (?, ?, ?, ?, ?, ?)",
                              where));
  MOTIONDB_TRY_STATUS(insert.bind_all(skeleton.name, skeleton.num_joints(), skeleton.num_channels(),
                                      skeleton.metres_per_unit, rig.has_fingers(), hash));
  MOTIONDB_TRY_STATUS(insert.run());
  const SkeletonId id = sqlite3_last_insert_rowid(impl_->db);

  MOTIONDB_TRY(Statement joint,
               impl_->prepare("INSERT INTO joint (skeleton_id, idx, name, parent, offset_x, "
                              "offset_y, offset_z, axis_w, axis_x, axis_y, axis_z, channels, "
                              "first_channel, end_site, role) "
                              "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                              impl_->where("joint", id, "skeleton_id")));
  for (int i = 0; i < skeleton.num_joints(); ++i) {
    const Joint& j = skeleton.joints[static_cast<std::size_t>(i)];
    const std::string& role = roles[static_cast<std::size_t>(i)];
    MOTIONDB_TRY_STATUS(joint.bind_all(id, i, j.name, j.parent, j.offset.x(), j.offset.y(),
                                       j.offset.z(), j.axis.w(), j.axis.x(), j.axis.y(), j.axis.z(),
                                       channels_text(j.channels), j.first_channel, j.end_site));
    if (role.empty()) {
      MOTIONDB_TRY_STATUS(joint.bind_null(15));
    } else {
      MOTIONDB_TRY_STATUS(joint.bind(15, role));
    }
    MOTIONDB_TRY_STATUS(joint.run());
    MOTIONDB_TRY_STATUS(joint.reset());
  }
  MOTIONDB_TRY_STATUS(savepoint.release());
  return id;
}

Result<TakeId> Store::insert_take(SessionId session, const NewTake& take, SkeletonId skeleton,
                                  const Motion& motion) {
  const std::string where = impl_->where("take");
  auto invalid = [&](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, where, take.source_path + ": " + what);
  };
  if (!is_hex_digest(take.sha256)) return invalid("sha256 must be 64 lower-case hex digits");
  if (take.format != "bvh" && take.format != "amc") {
    return invalid("format must be 'bvh' or 'amc', not '" + take.format + "'");
  }
  if (take.gesture.has_value() && take.gesture->empty()) return invalid("empty gesture label");
  if (const Status physical = check_frame_time(motion.frame_time, ""); !physical.ok()) {
    return invalid(physical.error().what());
  }
  if (motion.channels.cols() != motion.skeleton.num_channels()) {
    return invalid("channel matrix has " + std::to_string(motion.channels.cols()) +
                   " columns, the skeleton " + std::to_string(motion.skeleton.num_channels()) +
                   " channels");
  }
  MOTIONDB_TRY(Statement skeleton_row,
               impl_->prepare("SELECT channel_count FROM skeleton WHERE id = ?",
                              impl_->where("skeleton", skeleton)));
  MOTIONDB_TRY_STATUS(skeleton_row.bind(1, skeleton));
  MOTIONDB_TRY(const bool has_skeleton, skeleton_row.step());
  if (!has_skeleton) {
    return Error(ErrorCode::kNotFound, impl_->where("skeleton", skeleton), "no such skeleton");
  }
  if (skeleton_row.column_int64(0) != motion.channels.cols()) {
    return invalid("motion has " + std::to_string(motion.channels.cols()) + " channels, skeleton " +
                   std::to_string(skeleton) + " has " +
                   std::to_string(skeleton_row.column_int64(0)));
  }
  MOTIONDB_TRY(const std::optional<TakeId> existing, find_take_by_sha256(take.sha256));
  if (existing.has_value()) {
    return invalid("a file with sha256 " + take.sha256 + " is already imported as take " +
                   std::to_string(*existing));
  }
  const std::int64_t bytes = static_cast<std::int64_t>(motion.channels.size()) * 8;
  const std::int64_t limit = sqlite3_limit(impl_->db, SQLITE_LIMIT_LENGTH, -1);
  if (bytes > limit) {
    return Error(ErrorCode::kLimitExceeded, where,
                 take.source_path + ": channel matrix of " + std::to_string(bytes) +
                     " bytes exceeds the store's limit of " + std::to_string(limit) + " bytes");
  }

  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY(Statement* const insert,
               impl_->cached("INSERT INTO take (session_id, source_path, name, sha256, format, "
                             "skeleton_source, frame_time, frame_count, gesture, has_fingers, "
                             "skeleton_id) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                             "take"));
  {
    const ResetAfterUse reset(insert);
    MOTIONDB_TRY_STATUS(insert->bind_all(
        session, take.source_path, take.name, take.sha256, take.format, take.skeleton_source,
        motion.frame_time, motion.num_frames(), take.gesture, take.has_fingers, skeleton));
    MOTIONDB_TRY_STATUS(insert->run());
  }
  const TakeId id = sqlite3_last_insert_rowid(impl_->db);

  // Bound without a copy: `data` (or the matrix itself) outlives the statement.
  const std::string data = kChannelsAreTheirBlob ? std::string() : encode_channels(motion.channels);
  MOTIONDB_TRY(Statement channels,
               impl_->prepare("INSERT INTO take_channels (take_id, data) VALUES (?, ?)",
                              impl_->where("take_channels", id, "take_id")));
  MOTIONDB_TRY_STATUS(channels.bind(1, id));
  if (kChannelsAreTheirBlob) {
    MOTIONDB_TRY_STATUS(channels.bind_blob_static(
        2, motion.channels.data(), static_cast<std::size_t>(motion.channels.size()) * 8));
  } else {
    MOTIONDB_TRY_STATUS(channels.bind_blob_static(2, data.data(), data.size()));
  }
  MOTIONDB_TRY_STATUS(channels.run());
  MOTIONDB_TRY_STATUS(savepoint.release());
  return id;
}

Status Store::delete_take(TakeId take) {
  const std::string where = impl_->where("take", take);
  MOTIONDB_TRY(Statement find, impl_->prepare("SELECT skeleton_id FROM take WHERE id = ?", where));
  MOTIONDB_TRY_STATUS(find.bind(1, take));
  MOTIONDB_TRY(const bool found, find.step());
  if (!found) return Error(ErrorCode::kNotFound, where, "no such take");
  const SkeletonId skeleton = find.column_int64(0);

  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY(Statement remove, impl_->prepare("DELETE FROM take WHERE id = ?", where));
  MOTIONDB_TRY_STATUS(remove.bind(1, take));
  MOTIONDB_TRY_STATUS(remove.run());
  MOTIONDB_TRY(Statement orphan, impl_->prepare("DELETE FROM skeleton WHERE id = ?1 AND NOT EXISTS "
                                                "(SELECT 1 FROM take WHERE skeleton_id = ?1)",
                                                impl_->where("skeleton", skeleton)));
  MOTIONDB_TRY_STATUS(orphan.bind(1, skeleton));
  MOTIONDB_TRY_STATUS(orphan.run());
  return savepoint.release();
}

Result<std::optional<TakeId>> Store::find_take_by_sha256(std::string_view sha256_hex) const {
  // Cached: import asks twice per file (doc/performance.md, section 1).
  MOTIONDB_TRY(Statement* const find,
               impl_->cached("SELECT id FROM take WHERE sha256 = ?", "take"));
  const ResetAfterUse reset(find);
  MOTIONDB_TRY_STATUS(find->bind(1, lower(sha256_hex)));
  MOTIONDB_TRY(const bool found, find->step());
  if (!found) return std::optional<TakeId>();
  return std::optional<TakeId>(find->column_int64(0));
}

Result<TakeRecord> Store::get_take(TakeId take) const {
  const std::string where = impl_->where("take", take);
  MOTIONDB_TRY(
      Statement select,
      impl_->prepare(std::string("SELECT ") + kTakeColumns + " FROM take WHERE id = ?", where));
  MOTIONDB_TRY_STATUS(select.bind(1, take));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) return Error(ErrorCode::kNotFound, where, "no such take");
  return read_take_row(select);
}

Result<std::vector<TakeRecord>> Store::list_takes() const {
  MOTIONDB_TRY(Statement select,
               impl_->prepare(std::string("SELECT ") + kTakeColumns + " FROM take ORDER BY id",
                              impl_->where("take")));
  std::vector<TakeRecord> takes;
  for (;;) {
    MOTIONDB_TRY(const bool row, select.step());
    if (!row) break;
    takes.push_back(read_take_row(select));
  }
  return takes;
}

Result<StoredSkeleton> Store::load_skeleton(SkeletonId skeleton) const {
  const std::string where = impl_->where("skeleton", skeleton);
  MOTIONDB_TRY(Statement select,
               impl_->prepare("SELECT name, joint_count, channel_count, metres_per_unit, "
                              "has_fingers, sha256 FROM skeleton WHERE id = ?",
                              where));
  MOTIONDB_TRY_STATUS(select.bind(1, skeleton));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) return Error(ErrorCode::kNotFound, where, "no such skeleton");
  StoredSkeleton stored;
  stored.id = skeleton;
  stored.skeleton.name = select.column_text(0);
  const std::int64_t joint_count = select.column_int64(1);
  const std::int64_t channel_count = select.column_int64(2);
  stored.skeleton.metres_per_unit = select.column_double(3);
  stored.has_fingers = select.column_int64(4) != 0;
  stored.sha256 = select.column_text(5);

  const std::string joint_where = impl_->where("joint", skeleton, "skeleton_id");
  MOTIONDB_TRY(Statement joints,
               impl_->prepare("SELECT idx, name, parent, offset_x, offset_y, offset_z, axis_w, "
                              "axis_x, axis_y, axis_z, channels, first_channel, end_site, role "
                              "FROM joint WHERE skeleton_id = ? ORDER BY idx",
                              joint_where));
  MOTIONDB_TRY_STATUS(joints.bind(1, skeleton));
  for (;;) {
    MOTIONDB_TRY(const bool row, joints.step());
    if (!row) break;
    const std::int64_t idx = joints.column_int64(0);
    const std::string row_where = joint_where + ", idx " + std::to_string(idx);
    if (idx != static_cast<std::int64_t>(stored.skeleton.joints.size())) {
      return Error(ErrorCode::kCorrupt, row_where,
                   "joint indices are not 0.." + std::to_string(joint_count - 1));
    }
    Joint joint;
    joint.name = joints.column_text(1);
    joint.parent = static_cast<int>(joints.column_int64(2));
    joint.offset =
        Eigen::Vector3d(joints.column_double(3), joints.column_double(4), joints.column_double(5));
    joint.axis = Eigen::Quaterniond(joints.column_double(6), joints.column_double(7),
                                    joints.column_double(8), joints.column_double(9));
    for (const std::string& word : split_words(joints.column_text(10))) {
      const std::optional<ChannelType> type = channel_from_name(word);
      if (!type.has_value()) {
        return Error(ErrorCode::kCorrupt, row_where, "unknown channel '" + word + "'");
      }
      joint.channels.push_back(*type);
    }
    joint.first_channel = static_cast<int>(joints.column_int64(11));
    joint.end_site = joints.column_int64(12) != 0;
    stored.roles.push_back(joints.is_null(13) ? std::string() : joints.column_text(13));
    stored.skeleton.joints.push_back(std::move(joint));
  }
  if (static_cast<std::int64_t>(stored.skeleton.joints.size()) != joint_count) {
    return Error(ErrorCode::kCorrupt, where,
                 "joint_count is " + std::to_string(joint_count) + " but table joint has " +
                     std::to_string(stored.skeleton.joints.size()) + " rows");
  }
  Status valid = stored.skeleton.validate(where);
  if (!valid.ok()) return Error(ErrorCode::kCorrupt, where, valid.error().what());
  if (stored.skeleton.num_channels() != channel_count) {
    return Error(ErrorCode::kCorrupt, where,
                 "channel_count is " + std::to_string(channel_count) + " but the joints have " +
                     std::to_string(stored.skeleton.num_channels()) + " channels");
  }
  if (skeleton_hash(stored.skeleton, stored.roles) != stored.sha256) {
    return Error(ErrorCode::kCorrupt, where,
                 "joints do not match the skeleton's sha256 (rows were edited)");
  }
  stored.rig = rig_from_roles(stored.roles);
  return stored;
}

Result<StoredTake> Store::load_take(TakeId take) const {
  MOTIONDB_TRY(TakeRecord record, get_take(take));
  MOTIONDB_TRY(StoredSkeleton skeleton, load_skeleton(record.skeleton_id));
  const std::string where = impl_->where("take_channels", take, "take_id");
  MOTIONDB_TRY(Statement select,
               impl_->prepare("SELECT data FROM take_channels WHERE take_id = ?", where));
  MOTIONDB_TRY_STATUS(select.bind(1, take));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) return Error(ErrorCode::kCorrupt, where, "the take has no channel data");
  const std::string_view data = select.column_blob(0);
  const std::int64_t channels = skeleton.skeleton.num_channels();
  if (record.frame_count < 0 ||
      static_cast<std::uint64_t>(data.size()) != static_cast<std::uint64_t>(record.frame_count) *
                                                     static_cast<std::uint64_t>(channels) * 8) {
    return Error(ErrorCode::kCorrupt, where,
                 "data has " + std::to_string(data.size()) + " bytes, expected frame_count " +
                     std::to_string(record.frame_count) + " x " + std::to_string(channels) +
                     " channels x 8");
  }
  StoredTake stored;
  stored.motion.skeleton = std::move(skeleton.skeleton);
  stored.motion.frame_time = record.frame_time;
  stored.motion.channels.resize(record.frame_count, channels);
  decode_channels(data, &stored.motion.channels);
  stored.rig = std::move(skeleton.rig);
  stored.record = std::move(record);
  return stored;
}

Result<Motion> Store::load_motion(TakeId take) const {
  MOTIONDB_TRY(StoredTake stored, load_take(take));
  return std::move(stored.motion);
}

// --- Free functions ---------------------------------------------------------------------------

std::string skeleton_sha256(const Skeleton& skeleton, const HandRig& rig) {
  return skeleton_hash(skeleton, rig_roles(skeleton, rig));
}

HandRig rig_from_roles(const std::vector<std::string>& roles) {
  HandRig rig;
  // finger joints collected with their chain number, sorted afterwards
  std::array<std::array<std::vector<std::pair<long, int>>, kNumFingers>, 2> chains;
  for (std::size_t i = 0; i < roles.size(); ++i) {
    const int joint = static_cast<int>(i);
    const std::vector<std::string> parts = [&] {
      std::vector<std::string> out;
      std::string part;
      for (char c : roles[i]) {
        if (c == '.') {
          out.push_back(part);
          part.clear();
        } else {
          part.push_back(c);
        }
      }
      out.push_back(part);
      return out;
    }();
    if (parts.size() == 1 && parts[0] == "root") {
      rig.root = joint;
      continue;
    }
    if (parts.size() < 2) continue;
    int side = -1;
    for (int s = 0; s < 2; ++s) {
      if (parts[0] == side_name(static_cast<Side>(s))) side = s;
    }
    if (side < 0) continue;
    ArmRig& arm = rig.arms[static_cast<std::size_t>(side)];
    if (parts.size() == 2) {
      if (parts[1] == "shoulder") arm.shoulder = joint;
      if (parts[1] == "elbow") arm.elbow = joint;
      if (parts[1] == "wrist") arm.wrist = joint;
      continue;
    }
    if (parts.size() != 3) continue;
    for (int f = 0; f < kNumFingers; ++f) {
      if (parts[1] != finger_name(static_cast<Finger>(f))) continue;
      char* end = nullptr;
      const long number = std::strtol(parts[2].c_str(), &end, 10);
      if (end == parts[2].c_str() || *end != '\0') break;
      chains[static_cast<std::size_t>(side)][static_cast<std::size_t>(f)].emplace_back(number,
                                                                                       joint);
    }
  }
  for (std::size_t s = 0; s < 2; ++s) {
    for (std::size_t f = 0; f < static_cast<std::size_t>(kNumFingers); ++f) {
      auto& chain = chains[s][f];
      std::sort(chain.begin(), chain.end());
      for (const auto& [number, joint] : chain) rig.arms[s].fingers[f].push_back(joint);
    }
  }
  return rig;
}

}  // namespace motiondb
