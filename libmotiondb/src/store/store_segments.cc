// Store methods for schemas 2 and 4: segmentation settings, segments and their features (the 69 in
// segment_features, the context and wrist_pose families in segment_extra_features).
#include <string>
#include <vector>

#include "motiondb/store.h"
#include "store_impl.h"

namespace motiondb {

namespace {

// The columns of segment_features (the paper's 69) and of segment_extra_features (the 64 more).
std::vector<FeatureDef> paper_defs() {
  return {feature_defs().begin(), feature_defs().begin() + kNumFeatures};
}

// "INSERT INTO segment_features (segment_id, wrist_path_length, ...) VALUES (?, ?, ...)"
std::string feature_insert_sql(std::string_view table, const std::vector<FeatureDef>& defs) {
  std::string columns = "segment_id";
  std::string values = "?";
  for (const FeatureDef& def : defs) {
    columns += ", " + def.name;
    values += ", ?";
  }
  return "INSERT INTO " + std::string(table) + " (" + columns + ") VALUES (" + values + ")";
}

std::string feature_columns(std::string_view table, const std::vector<FeatureDef>& defs) {
  std::string columns;
  for (const FeatureDef& def : defs) {
    columns += ", ";
    columns += table;
    columns += '.';
    columns += def.name;
  }
  return columns;
}

}  // namespace

Status Store::ensure_feature_defs() {
  {
    MOTIONDB_TRY(sqlite::Statement* const count_defs,
                 impl_->cached("SELECT count(*) FROM feature_def", "feature_def"));
    MOTIONDB_TRY(const bool row, count_defs->step());
    const std::int64_t count = row ? count_defs->column_int64(0) : 0;
    MOTIONDB_TRY_STATUS(count_defs->reset());
    if (count == static_cast<std::int64_t>(feature_defs().size())) return Status();
  }
  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY_STATUS(sqlite::execute(impl_->db, "DELETE FROM feature_def",
                                      impl_->where("feature_def"), "clearing feature_def"));
  MOTIONDB_TRY(sqlite::Statement insert,
               impl_->prepare("INSERT INTO feature_def (idx, name, unit, definition, family) "
                              "VALUES (?, ?, ?, ?, ?)",
                              impl_->where("feature_def")));
  for (const FeatureDef& def : feature_defs()) {
    MOTIONDB_TRY_STATUS(insert.bind_all(def.index, def.name, def.unit, def.definition, def.family));
    MOTIONDB_TRY_STATUS(insert.run());
    MOTIONDB_TRY_STATUS(insert.reset());
  }
  return savepoint.release();
}

Result<std::int64_t> Store::insert_segmentation_params(std::string_view settings) {
  {
    // Cached: import asks once per take.
    MOTIONDB_TRY(sqlite::Statement* const find,
                 impl_->cached("SELECT id FROM segmentation_params WHERE settings = ?",
                               "segmentation_params"));
    const ResetAfterUse reset(find);
    MOTIONDB_TRY_STATUS(find->bind(1, settings));
    MOTIONDB_TRY(const bool found, find->step());
    if (found) return find->column_int64(0);
  }
  MOTIONDB_TRY(sqlite::Statement insert,
               impl_->prepare("INSERT INTO segmentation_params (settings, created_at) "
                              "VALUES (?, strftime('%Y-%m-%dT%H:%M:%SZ', 'now'))",
                              impl_->where("segmentation_params")));
  MOTIONDB_TRY_STATUS(insert.bind(1, settings));
  MOTIONDB_TRY_STATUS(insert.run());
  return static_cast<std::int64_t>(sqlite3_last_insert_rowid(impl_->db));
}

Status Store::insert_segments(TakeId take, std::int64_t params_id,
                              const std::vector<DescribedSegment>& segments,
                              const std::optional<std::string>& gesture) {
  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY_STATUS(ensure_feature_defs());
  // Cached per connection: compiling these statements cost more than inserting a take's rows
  // with them (doc/performance.md, store bench).
  static const std::string kSegmentSql =
      "INSERT INTO segment (take_id, params_id, scheme, hand, ordinal, first_frame, last_frame, "
      "phase, gesture, d_first, d_last, u_first, u_last, rest_frames) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)";
  static const std::string kFeaturesSql = feature_insert_sql("segment_features", paper_defs());
  static const std::string kExtraSql =
      feature_insert_sql("segment_extra_features", extra_feature_defs());
  MOTIONDB_TRY(sqlite::Statement* const insert_ptr, impl_->cached(kSegmentSql, "segment"));
  MOTIONDB_TRY(sqlite::Statement* const features_ptr,
               impl_->cached(kFeaturesSql, "segment_features"));
  MOTIONDB_TRY(sqlite::Statement* const extra_ptr,
               impl_->cached(kExtraSql, "segment_extra_features"));
  sqlite::Statement& insert = *insert_ptr;
  sqlite::Statement& insert_features = *features_ptr;
  sqlite::Statement& insert_extra = *extra_ptr;
  int ordinal = 0;
  for (size_t i = 0; i < segments.size(); ++i) {
    const DescribedSegment& s = segments[i];
    if (i > 0 &&
        (segments[i - 1].scheme != s.scheme || segments[i - 1].segment.hand != s.segment.hand)) {
      ordinal = 0;
    }
    MOTIONDB_TRY_STATUS(insert.bind_all(take, params_id, scheme_name(s.scheme),
                                        side_name(s.segment.hand), ordinal++, s.segment.first_frame,
                                        s.segment.last_frame, phase_name(s.segment.phase), gesture,
                                        s.segment.d_first, s.segment.d_last, s.segment.u_first,
                                        s.segment.u_last, s.segment.rest_frames));
    MOTIONDB_TRY_STATUS(insert.run());
    MOTIONDB_TRY_STATUS(insert.reset());
    const std::int64_t segment_id = sqlite3_last_insert_rowid(impl_->db);
    MOTIONDB_TRY_STATUS(insert_features.bind(1, segment_id));
    for (int f = 0; f < kNumFeatures; ++f) {
      MOTIONDB_TRY_STATUS(insert_features.bind(f + 2, s.features[f]));
    }
    MOTIONDB_TRY_STATUS(insert_features.run());
    MOTIONDB_TRY_STATUS(insert_features.reset());
    MOTIONDB_TRY_STATUS(insert_extra.bind(1, segment_id));
    for (int f = 0; f < kNumExtraFeatures; ++f) {
      MOTIONDB_TRY_STATUS(insert_extra.bind(f + 2, s.extra[f]));
    }
    MOTIONDB_TRY_STATUS(insert_extra.run());
    MOTIONDB_TRY_STATUS(insert_extra.reset());
  }
  return savepoint.release();
}

Status Store::delete_all_segments() {
  MOTIONDB_TRY_STATUS(sqlite::execute(impl_->db, "DELETE FROM gesture_instance",
                                      impl_->where("gesture_instance"), "deleting instances"));
  return sqlite::execute(impl_->db, "DELETE FROM segment", impl_->where("segment"),
                         "deleting segments");
}

Status Store::insert_gesture_instances(TakeId take, std::int64_t params_id,
                                       const std::vector<GestureInstance>& instances,
                                       const std::optional<std::string>& gesture) {
  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  static const std::string kSql =
      "INSERT INTO gesture_instance (take_id, params_id, hands, first_frame, last_frame, gesture, "
      "segments) VALUES (?, ?, ?, ?, ?, ?, ?)";
  MOTIONDB_TRY(sqlite::Statement* const insert, impl_->cached(kSql, "gesture_instance"));
  for (const GestureInstance& i : instances) {
    MOTIONDB_TRY_STATUS(insert->bind_all(take, params_id, instance_hands_name(i.hands),
                                         i.first_frame, i.last_frame, gesture, i.segments));
    MOTIONDB_TRY_STATUS(insert->run());
    MOTIONDB_TRY_STATUS(insert->reset());
  }
  return savepoint.release();
}

Result<std::vector<InstanceRecord>> Store::list_gesture_instances(
    std::optional<TakeId> take) const {
  MOTIONDB_TRY(
      sqlite::Statement select,
      impl_->prepare("SELECT gesture_instance.id, take_id, take.name, params_id, hands, "
                     "first_frame, last_frame, gesture_instance.gesture, segments "
                     "FROM gesture_instance JOIN take ON take.id = gesture_instance.take_id "
                     "WHERE ?1 IS NULL OR take_id = ?1 ORDER BY take_id, first_frame, hands",
                     impl_->where("gesture_instance")));
  if (take.has_value()) {
    MOTIONDB_TRY_STATUS(select.bind(1, *take));
  } else {
    MOTIONDB_TRY_STATUS(select.bind_null(1));
  }
  std::vector<InstanceRecord> out;
  for (;;) {
    MOTIONDB_TRY(const bool row, select.step());
    if (!row) break;
    InstanceRecord r;
    r.id = select.column_int64(0);
    r.take_id = select.column_int64(1);
    r.take_name = select.column_text(2);
    r.params_id = select.column_int64(3);
    Result<InstanceHands> hands = parse_instance_hands(select.column_text(4));
    if (!hands.ok()) {
      return Error(ErrorCode::kCorrupt, impl_->where("gesture_instance", r.id),
                   hands.error().what());
    }
    r.instance.hands = hands.value();
    r.instance.first_frame = static_cast<int>(select.column_int64(5));
    r.instance.last_frame = static_cast<int>(select.column_int64(6));
    r.gesture = select.column_optional_text(7);
    r.instance.segments = static_cast<int>(select.column_int64(8));
    out.push_back(std::move(r));
  }
  return out;
}

Result<std::int64_t> Store::count_segments(Scheme scheme) const {
  MOTIONDB_TRY(
      sqlite::Statement count,
      impl_->prepare("SELECT count(*) FROM segment WHERE scheme = ?", impl_->where("segment")));
  MOTIONDB_TRY_STATUS(count.bind(1, scheme_name(scheme)));
  MOTIONDB_TRY(const bool row, count.step());
  return row ? count.column_int64(0) : 0;
}

namespace {

std::string segment_select_sql(std::string_view where_clause) {
  return "SELECT segment.id, segment.take_id, take.name, segment.params_id, segment.ordinal, "
         "segment.hand, segment.phase, segment.first_frame, segment.last_frame, segment.gesture, "
         "segment.d_first, segment.d_last, segment.u_first, segment.u_last, segment.scheme, "
         "coalesce(segment.rest_frames, 0)" +
         feature_columns("segment_features", paper_defs()) +
         ", segment_extra_features.segment_id IS NOT NULL" +
         feature_columns("segment_extra_features", extra_feature_defs()) +
         " FROM segment JOIN take ON take.id = segment.take_id"
         " JOIN segment_features ON segment_features.segment_id = segment.id"
         " LEFT JOIN segment_extra_features ON segment_extra_features.segment_id = segment.id"
         " WHERE " +
         std::string(where_clause) + " ORDER BY segment.id";
}

Result<SegmentRecord> read_segment_row(const sqlite::Statement& select,
                                       const internal::StoreConnection& impl) {
  SegmentRecord r;
  r.id = select.column_int64(0);
  r.take_id = select.column_int64(1);
  r.take_name = select.column_text(2);
  r.params_id = select.column_int64(3);
  r.ordinal = static_cast<int>(select.column_int64(4));
  const std::string hand = select.column_text(5);
  if (hand != "left" && hand != "right") {
    return Error(ErrorCode::kCorrupt, impl.where("segment", r.id), "unknown hand '" + hand + "'");
  }
  r.segment.hand = hand == "left" ? Side::kLeft : Side::kRight;
  Result<Phase> parsed = parse_phase(select.column_text(6));
  if (!parsed.ok()) {
    return Error(ErrorCode::kCorrupt, impl.where("segment", r.id), parsed.error().what());
  }
  r.segment.phase = parsed.value();
  r.segment.first_frame = static_cast<int>(select.column_int64(7));
  r.segment.last_frame = static_cast<int>(select.column_int64(8));
  r.gesture = select.column_optional_text(9);
  r.segment.d_first = select.column_double(10);
  r.segment.d_last = select.column_double(11);
  r.segment.u_first = select.column_double(12);
  r.segment.u_last = select.column_double(13);
  r.scheme = select.column_text(14) == "two_phase" ? Scheme::kTwoPhase : Scheme::kFivePhase;
  r.segment.rest_frames = static_cast<int>(select.column_int64(15));
  constexpr int kFirstFeature = 16;
  for (int f = 0; f < kNumFeatures; ++f) r.features[f] = select.column_double(kFirstFeature + f);
  constexpr int kExtraFlag = kFirstFeature + kNumFeatures;
  if (select.column_int64(kExtraFlag) != 0) {
    ExtraFeatureVector extra;
    for (int f = 0; f < kNumExtraFeatures; ++f) {
      extra[f] = select.column_double(kExtraFlag + 1 + f);
    }
    r.extra = extra;
  }
  return r;
}

}  // namespace

Result<SegmentRecord> Store::get_segment(std::int64_t segment) const {
  // Cached: a query reads hundreds of segments one by one, and compiling this join cost more than
  // running it (a fifth of a batch query's time, doc/performance.md section 8).
  static const std::string sql = segment_select_sql("segment.id = ?1");
  MOTIONDB_TRY(sqlite::Statement* const select, impl_->cached(sql, "segment"));
  MOTIONDB_TRY_STATUS(select->bind(1, segment));
  MOTIONDB_TRY(const bool row, select->step());
  Result<SegmentRecord> record =
      row ? read_segment_row(*select, *impl_)
          : Result<SegmentRecord>(
                Error(ErrorCode::kNotFound, impl_->where("segment", segment), "no such segment"));
  // Reset now: a cached statement left inside its result would hold the read snapshot open.
  MOTIONDB_TRY_STATUS(select->reset());
  return record;
}

Result<std::optional<std::string>> Store::segmentation_settings() const {
  // Most stores have one settings row: every segment then uses it (params_id is a foreign key),
  // and counting a million segments by params_id (a fifth of a query at 1M) is not needed.
  MOTIONDB_TRY(
      sqlite::Statement only,
      impl_->prepare("SELECT settings FROM segmentation_params WHERE (SELECT count(*) FROM "
                     "segmentation_params) = 1 AND EXISTS (SELECT 1 FROM segment)",
                     impl_->where("segmentation_params")));
  MOTIONDB_TRY(const bool single, only.step());
  if (single) return std::optional<std::string>(only.column_text(0));
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT settings FROM segmentation_params WHERE id = (SELECT "
                              "params_id FROM segment GROUP BY params_id ORDER BY count(*) DESC, "
                              "params_id DESC LIMIT 1)",
                              impl_->where("segmentation_params")));
  MOTIONDB_TRY(const bool row, select.step());
  if (!row) return std::optional<std::string>();
  return std::optional<std::string>(select.column_text(0));
}

Result<std::vector<SegmentRecord>> Store::list_segments(Scheme scheme,
                                                        std::optional<Phase> phase) const {
  const std::string sql =
      segment_select_sql("segment.scheme = ?1 AND (?2 IS NULL OR segment.phase = ?2)");
  MOTIONDB_TRY(sqlite::Statement select, impl_->prepare(sql, impl_->where("segment")));
  MOTIONDB_TRY_STATUS(select.bind(1, scheme_name(scheme)));
  if (phase.has_value()) {
    MOTIONDB_TRY_STATUS(select.bind(2, phase_name(*phase)));
  } else {
    MOTIONDB_TRY_STATUS(select.bind_null(2));
  }
  std::vector<SegmentRecord> out;
  while (true) {
    MOTIONDB_TRY(const bool row, select.step());
    if (!row) break;
    MOTIONDB_TRY(SegmentRecord r, read_segment_row(select, *impl_));
    out.push_back(std::move(r));
  }
  return out;
}

Result<std::vector<std::int64_t>> Store::list_segment_ids(Scheme scheme, Phase phase) const {
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT segment.id FROM segment JOIN segment_features ON "
                              "segment_features.segment_id = segment.id WHERE segment.scheme = ?1 "
                              "AND segment.phase = ?2 ORDER BY segment.id",
                              impl_->where("segment")));
  MOTIONDB_TRY_STATUS(select.bind(1, scheme_name(scheme)));
  MOTIONDB_TRY_STATUS(select.bind(2, phase_name(phase)));
  return select.first_column_int64();
}

}  // namespace motiondb
