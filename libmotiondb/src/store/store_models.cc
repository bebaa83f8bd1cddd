// Store methods for schema 3: models, metrics, phase indices and evaluations.
#include <cmath>
#include <iterator>
#include <set>
#include <string>

#include "motiondb/sha256.h"
#include "motiondb/store.h"
#include "store_impl.h"
#include "util/byte_codec.h"

namespace motiondb {

namespace {

std::string vector_blob(const Eigen::VectorXd& v) {
  byte_codec::ByteWriter bytes;
  bytes.reserve(static_cast<size_t>(v.size()) * sizeof(double));
  for (Eigen::Index i = 0; i < v.size(); ++i) bytes.f64(v[i]);
  return bytes.take();
}

Result<Eigen::VectorXd> blob_vector(std::string_view bytes, const std::string& where) {
  if (bytes.size() % sizeof(double) != 0 || bytes.empty()) {
    return Error(ErrorCode::kCorrupt, where,
                 "vector blob of " + std::to_string(bytes.size()) + " bytes");
  }
  Eigen::VectorXd v(static_cast<Eigen::Index>(bytes.size() / sizeof(double)));
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    v[i] = byte_codec::get_f64_at(bytes, static_cast<std::size_t>(i) * sizeof(double));
  }
  if (!v.allFinite()) return Error(ErrorCode::kCorrupt, where, "vector blob holds NaN or infinity");
  return v;
}

}  // namespace

std::filesystem::path store_index_folder(const std::filesystem::path& store_path) {
  std::filesystem::path folder = store_path;
  folder += ".indices";
  return folder;
}

namespace internal {

// Lexically, after making both absolute: a folder reached through a symbolic link keeps the name
// it was given, so that the recorded path follows the store when the link's target moves.
Result<std::string> recorded_index_path(const std::filesystem::path& store_path,
                                        const std::filesystem::path& header) {
  std::error_code ec;
  const std::filesystem::path folder =
      std::filesystem::absolute(store_index_folder(store_path), ec).lexically_normal();
  const std::filesystem::path file =
      ec ? std::filesystem::path() : std::filesystem::absolute(header, ec).lexically_normal();
  const std::filesystem::path relative = ec ? file : file.lexically_relative(folder);
  if (ec || relative.empty() || relative.is_absolute()) {
    return Error(ErrorCode::kInvalidInput, header.string(),
                 "cannot be recorded relative to the store's index folder " +
                     store_index_folder(store_path).string());
  }
  return relative.string();
}

std::filesystem::path resolved_index_path(const std::filesystem::path& store_path,
                                          const std::string& recorded) {
  return (store_index_folder(store_path) / recorded).lexically_normal();
}

}  // namespace internal

Result<std::int64_t> Store::insert_model(const Model& model, const ModelProvenance& provenance) {
  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY(sqlite::Statement insert,
               impl_->prepare(
                   "INSERT INTO model (created_at, source, source_store, spec, "
                   "segmentation_params_id, training_segments, training_set_sha256, feature_mean, "
                   "feature_stddev, rbm, rbm_sha256, rbm_final_error) VALUES "
                   "(strftime('%Y-%m-%dT%H:%M:%SZ', 'now'), ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                   impl_->where("model")));
  MOTIONDB_TRY_STATUS(
      insert.bind_all(provenance.source, provenance.source_store, model.spec().to_string()));
  if (provenance.segmentation_params_id.has_value()) {
    MOTIONDB_TRY_STATUS(insert.bind(4, *provenance.segmentation_params_id));
  } else {
    MOTIONDB_TRY_STATUS(insert.bind_null(4));
  }
  MOTIONDB_TRY_STATUS(insert.bind(5, provenance.training_segments));
  MOTIONDB_TRY_STATUS(insert.bind(6, provenance.training_set_sha256));
  const std::string mean = vector_blob(model.mean());
  const std::string stddev = vector_blob(model.stddev());
  MOTIONDB_TRY_STATUS(insert.bind_blob(7, mean.data(), mean.size()));
  MOTIONDB_TRY_STATUS(insert.bind_blob(8, stddev.data(), stddev.size()));
  std::string rbm_blob;
  if (model.rbm().has_value()) {
    rbm_blob = model.rbm()->serialize();
    MOTIONDB_TRY_STATUS(insert.bind_blob(9, rbm_blob.data(), rbm_blob.size()));
    MOTIONDB_TRY_STATUS(insert.bind(10, to_hex(sha256(rbm_blob))));
    const auto& errors = model.rbm()->reconstruction_errors();
    if (errors.empty()) {
      MOTIONDB_TRY_STATUS(insert.bind_null(11));
    } else {
      MOTIONDB_TRY_STATUS(insert.bind(11, errors.back()));
    }
  } else {
    MOTIONDB_TRY_STATUS(insert.bind_null(9));
    MOTIONDB_TRY_STATUS(insert.bind_null(10));
    MOTIONDB_TRY_STATUS(insert.bind_null(11));
  }
  MOTIONDB_TRY_STATUS(insert.run());
  const std::int64_t id = sqlite3_last_insert_rowid(impl_->db);

  MOTIONDB_TRY(sqlite::Statement insert_metric,
               impl_->prepare("INSERT INTO metric (model_id, phase, weights, weights_sha256, "
                              "dimension, nonzero_weights, c, triplets, violated, objective, "
                              "duality_gap, iterations, converged, targets, selection) "
                              "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                              impl_->where("metric")));
  for (const auto& [phase, metric] : model.metrics()) {
    const std::string blob = serialize_metric(metric);
    const MetricReport& r = metric.report;
    MOTIONDB_TRY_STATUS(insert_metric.bind(1, id));
    MOTIONDB_TRY_STATUS(insert_metric.bind(2, phase_name(phase)));
    MOTIONDB_TRY_STATUS(insert_metric.bind_blob(3, blob.data(), blob.size()));
    MOTIONDB_TRY_STATUS(insert_metric.bind(4, to_hex(sha256(blob))));
    MOTIONDB_TRY_STATUS(insert_metric.bind(5, static_cast<std::int64_t>(metric.weights.size())));
    MOTIONDB_TRY_STATUS(
        insert_metric.bind(6, static_cast<std::int64_t>((metric.weights.array() > 0).count())));
    MOTIONDB_TRY_STATUS(insert_metric.bind(7, metric.options.c));
    MOTIONDB_TRY_STATUS(insert_metric.bind(8, r.triplets));
    MOTIONDB_TRY_STATUS(insert_metric.bind(9, r.violated));
    MOTIONDB_TRY_STATUS(insert_metric.bind(10, r.objective));
    MOTIONDB_TRY_STATUS(insert_metric.bind(11, r.duality_gap));
    MOTIONDB_TRY_STATUS(insert_metric.bind(12, static_cast<std::int64_t>(r.iterations)));
    MOTIONDB_TRY_STATUS(insert_metric.bind(13, r.converged));
    MOTIONDB_TRY_STATUS(insert_metric.bind(14, static_cast<std::int64_t>(metric.targets)));
    MOTIONDB_TRY_STATUS(insert_metric.bind(15, metric.selection));
    MOTIONDB_TRY_STATUS(insert_metric.run());
    MOTIONDB_TRY_STATUS(insert_metric.reset());
  }
  MOTIONDB_TRY_STATUS(savepoint.release());
  return id;
}

Result<ModelRecord> Store::get_model(std::int64_t model) const {
  const std::string where = impl_->where("model", model);
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT created_at, source, source_store, spec, "
                              "segmentation_params_id, training_segments, training_set_sha256, "
                              "rbm_sha256 FROM model WHERE id = ?",
                              where));
  MOTIONDB_TRY_STATUS(select.bind(1, model));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) {
    return Error(ErrorCode::kNotFound, where,
                 "no such model; run `motiondb index --db " + impl_->where() + "`");
  }
  ModelRecord record;
  record.id = model;
  record.created_at = select.column_text(0);
  record.provenance.source = select.column_text(1);
  record.provenance.source_store = select.column_optional_text(2);
  record.spec = select.column_text(3);
  if (!select.is_null(4)) record.provenance.segmentation_params_id = select.column_int64(4);
  record.provenance.training_segments = select.column_int64(5);
  record.provenance.training_set_sha256 = select.column_text(6);
  record.rbm_sha256 = select.column_optional_text(7);
  MOTIONDB_TRY(sqlite::Statement metrics,
               impl_->prepare("SELECT phase, weights_sha256 FROM metric WHERE model_id = ?",
                              impl_->where("metric")));
  MOTIONDB_TRY_STATUS(metrics.bind(1, model));
  while (true) {
    MOTIONDB_TRY(const bool row, metrics.step());
    if (!row) break;
    Result<Phase> phase = parse_phase(metrics.column_text(0));
    if (!phase.ok()) return Error(ErrorCode::kCorrupt, where, phase.error().what());
    record.metric_sha256[phase.value()] = metrics.column_text(1);
  }
  return record;
}

Result<Model> Store::load_model(std::int64_t model) const {
  const std::string where = impl_->where("model", model);
  MOTIONDB_TRY(const ModelRecord record, get_model(model));
  MOTIONDB_TRY(
      sqlite::Statement select,
      impl_->prepare("SELECT feature_mean, feature_stddev, rbm FROM model WHERE id = ?", where));
  MOTIONDB_TRY_STATUS(select.bind(1, model));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) return Error(ErrorCode::kNotFound, where, "no such model");
  MOTIONDB_TRY(Eigen::VectorXd mean, blob_vector(select.column_blob(0), where + ", feature_mean"));
  MOTIONDB_TRY(Eigen::VectorXd stddev,
               blob_vector(select.column_blob(1), where + ", feature_stddev"));
  std::optional<Rbm> rbm;
  if (!select.is_null(2)) {
    const std::string_view blob = select.column_blob(2);
    if (!record.rbm_sha256.has_value() || to_hex(sha256(blob)) != *record.rbm_sha256) {
      return Error(ErrorCode::kCorrupt, where + ", rbm", "the RBM blob does not match rbm_sha256");
    }
    MOTIONDB_TRY(Rbm parsed, Rbm::deserialize(blob, where + ", rbm"));
    rbm = std::move(parsed);
  }
  MOTIONDB_TRY(ModelSpec spec, ModelSpec::parse(record.spec));
  MOTIONDB_TRY(
      sqlite::Statement metrics,
      impl_->prepare("SELECT phase, weights, weights_sha256, targets, selection FROM metric "
                     "WHERE model_id = ?",
                     impl_->where("metric")));
  MOTIONDB_TRY_STATUS(metrics.bind(1, model));
  std::map<Phase, MetricWeights> weights;
  while (true) {
    MOTIONDB_TRY(const bool row, metrics.step());
    if (!row) break;
    const std::string phase_text = metrics.column_text(0);
    const std::string metric_where =
        impl_->where("metric") + ", model " + std::to_string(model) + " phase " + phase_text;
    Result<Phase> phase = parse_phase(phase_text);
    if (!phase.ok()) return Error(ErrorCode::kCorrupt, metric_where, phase.error().what());
    const std::string_view blob = metrics.column_blob(1);
    if (to_hex(sha256(blob)) != metrics.column_text(2)) {
      return Error(ErrorCode::kCorrupt, metric_where,
                   "the weights blob does not match weights_sha256");
    }
    MOTIONDB_TRY(MetricWeights parsed, deserialize_metric(blob, metric_where));
    parsed.targets = static_cast<int>(metrics.column_int64(3));
    parsed.selection = metrics.column_text(4);
    weights[phase.value()] = std::move(parsed);
  }
  return Model::from_parts(std::move(spec), std::move(mean), std::move(stddev), std::move(rbm),
                           std::move(weights), where);
}

Result<std::optional<std::int64_t>> Store::latest_model() const {
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT max(id) FROM model", impl_->where("model")));
  MOTIONDB_TRY(const bool row, select.step());
  if (!row || select.is_null(0)) return std::optional<std::int64_t>();
  return std::optional<std::int64_t>(select.column_int64(0));
}

Result<std::vector<PhaseIndexRecord>> Store::replace_phase_indices(
    std::int64_t model, const std::vector<PhaseIndexRecord>& records) {
  std::set<Phase> phases;
  for (const PhaseIndexRecord& r : records) {
    if (r.model_id != model) {
      return Error(ErrorCode::kInvalidInput, impl_->where("phase_index"),
                   "a record of model " + std::to_string(r.model_id) +
                       " among the indices of model " + std::to_string(model));
    }
    if (!phases.insert(r.phase).second) {
      return Error(ErrorCode::kInvalidInput, impl_->where("phase_index"),
                   std::string("two indices of phase ") + phase_name(r.phase) + " for model " +
                       std::to_string(model));
    }
  }
  MOTIONDB_TRY(Savepoint savepoint, Savepoint::begin(impl_.get()));
  MOTIONDB_TRY(const std::vector<std::int64_t> indexed, indexed_models());
  std::vector<PhaseIndexRecord> dropped;
  for (const std::int64_t other : indexed) {
    if (other == model) continue;
    MOTIONDB_TRY(std::vector<PhaseIndexRecord> rows, list_phase_indices(other));
    dropped.insert(dropped.end(), std::make_move_iterator(rows.begin()),
                   std::make_move_iterator(rows.end()));
  }
  {
    MOTIONDB_TRY(sqlite::Statement clear,
                 impl_->prepare("DELETE FROM phase_index", impl_->where("phase_index")));
    MOTIONDB_TRY_STATUS(clear.run());
  }
  for (const PhaseIndexRecord& record : records) {
    MOTIONDB_TRY(const std::string recorded,
                 internal::recorded_index_path(impl_->path, record.header_path));
    MOTIONDB_TRY(sqlite::Statement insert,
                 impl_->prepare("INSERT INTO phase_index (model_id, phase, header_path, points, "
                                "dimension, algorithm, header_sha256, built_at) VALUES "
                                "(?, ?, ?, ?, ?, ?, ?, strftime('%Y-%m-%dT%H:%M:%SZ', 'now'))",
                                impl_->where("phase_index")));
    MOTIONDB_TRY_STATUS(insert.bind_all(record.model_id, phase_name(record.phase), recorded,
                                        record.points, record.dimension, record.algorithm,
                                        record.header_sha256));
    MOTIONDB_TRY_STATUS(insert.run());
  }
  MOTIONDB_TRY_STATUS(savepoint.release());
  return dropped;
}

Result<std::vector<std::int64_t>> Store::indexed_models() const {
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT DISTINCT model_id FROM phase_index ORDER BY model_id DESC",
                              impl_->where("phase_index")));
  return select.first_column_int64();
}

Result<std::vector<PhaseIndexRecord>> Store::list_phase_indices(std::int64_t model) const {
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT phase, header_path, points, dimension, algorithm, "
                              "header_sha256 FROM phase_index WHERE model_id = ? ORDER BY phase",
                              impl_->where("phase_index")));
  MOTIONDB_TRY_STATUS(select.bind(1, model));
  std::vector<PhaseIndexRecord> out;
  while (true) {
    MOTIONDB_TRY(const bool row, select.step());
    if (!row) break;
    PhaseIndexRecord r;
    r.model_id = model;
    Result<Phase> phase = parse_phase(select.column_text(0));
    if (!phase.ok()) {
      return Error(ErrorCode::kCorrupt, impl_->where("phase_index"), phase.error().what());
    }
    r.phase = phase.value();
    r.header_path = internal::resolved_index_path(impl_->path, select.column_text(1)).string();
    r.points = select.column_int64(2);
    r.dimension = static_cast<int>(select.column_int64(3));
    r.algorithm = select.column_text(4);
    r.header_sha256 = select.column_text(5);
    out.push_back(std::move(r));
  }
  return out;
}

Result<std::int64_t> Store::delete_models_before(std::int64_t model) {
  // metric and phase_index rows go with their model (ON DELETE CASCADE); evaluation.model_id
  // becomes NULL (ON DELETE SET NULL).
  MOTIONDB_TRY(sqlite::Statement remove,
               impl_->prepare("DELETE FROM model WHERE id < ?", impl_->where("model")));
  MOTIONDB_TRY_STATUS(remove.bind(1, model));
  MOTIONDB_TRY_STATUS(remove.run());
  return static_cast<std::int64_t>(sqlite3_changes(impl_->db));
}

Result<std::int64_t> Store::insert_evaluation(const EvaluationRecord& r) {
  MOTIONDB_TRY(sqlite::Statement insert,
               impl_->prepare("INSERT INTO evaluation (created_at, protocol, configuration, spec, "
                              "dataset_sha256, segments, accuracy, take_vote_accuracy, "
                              "result_json, model_id) VALUES "
                              "(strftime('%Y-%m-%dT%H:%M:%SZ', 'now'), ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                              impl_->where("evaluation")));
  MOTIONDB_TRY_STATUS(
      insert.bind_all(r.protocol, r.configuration, r.spec, r.dataset_sha256, r.segments));
  auto bind_optional = [&](int index, const std::optional<double>& value) -> Status {
    return value.has_value() ? insert.bind(index, *value) : insert.bind_null(index);
  };
  MOTIONDB_TRY_STATUS(bind_optional(6, r.accuracy));
  MOTIONDB_TRY_STATUS(bind_optional(7, r.take_vote_accuracy));
  MOTIONDB_TRY_STATUS(insert.bind(8, r.result_json));
  if (r.model_id.has_value()) {
    MOTIONDB_TRY_STATUS(insert.bind(9, *r.model_id));
  } else {
    MOTIONDB_TRY_STATUS(insert.bind_null(9));
  }
  MOTIONDB_TRY_STATUS(insert.run());
  return static_cast<std::int64_t>(sqlite3_last_insert_rowid(impl_->db));
}

Status Store::put_instance_calibration(std::int64_t model, const InstanceCalibration& c) {
  const std::string where = impl_->where("instance_calibration", model);
  if (c.takes_queried < 0 || c.instances < 0 || c.median_cost.has_value() != (c.instances > 0) ||
      (c.median_cost && !(*c.median_cost > 0 && std::isfinite(*c.median_cost)))) {
    return Error(ErrorCode::kInvalidInput, where,
                 "a calibration has a positive median cost exactly when it has instances");
  }
  MOTIONDB_TRY(sqlite::Statement insert,
               impl_->prepare("INSERT OR REPLACE INTO instance_calibration (model_id, "
                              "takes_queried, instances, median_cost, computed_at) VALUES "
                              "(?, ?, ?, ?, strftime('%Y-%m-%dT%H:%M:%SZ', 'now'))",
                              where));
  MOTIONDB_TRY_STATUS(
      insert.bind_all(model, std::int64_t{c.takes_queried}, std::int64_t{c.instances}));
  MOTIONDB_TRY_STATUS(c.median_cost ? insert.bind(4, *c.median_cost) : insert.bind_null(4));
  return insert.run();
}

Result<std::optional<InstanceCalibration>> Store::get_instance_calibration(
    std::int64_t model) const {
  const std::string where = impl_->where("instance_calibration", model);
  MOTIONDB_TRY(sqlite::Statement select,
               impl_->prepare("SELECT takes_queried, instances, median_cost FROM "
                              "instance_calibration WHERE model_id = ?",
                              where));
  MOTIONDB_TRY_STATUS(select.bind(1, model));
  MOTIONDB_TRY(const bool found, select.step());
  if (!found) return std::optional<InstanceCalibration>();
  InstanceCalibration c;
  c.takes_queried = static_cast<int>(select.column_int64(0));
  c.instances = static_cast<int>(select.column_int64(1));
  if (!select.is_null(2)) c.median_cost = select.column_double(2);
  return std::optional<InstanceCalibration>(c);
}

}  // namespace motiondb
