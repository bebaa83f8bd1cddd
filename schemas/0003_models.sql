-- motiondb store, schema version 3: learned models (standardization, RBM, per-phase metric
-- weights), the phase indices built from them, and evaluation results. doc/schema.md describes
-- every column. Never edit this file once released: add 0004_....sql instead.

CREATE TABLE model (
  id                      INTEGER PRIMARY KEY AUTOINCREMENT,
  created_at              TEXT    NOT NULL,
  -- how the metric's triplets were formed: gesture labels, finger-motion similarity, or a model
  -- copied from another store (motiondb index --model-from)
  source                  TEXT    NOT NULL CHECK (source IN ('labels', 'finger_motion', 'transferred')),
  source_store            TEXT,
  spec                    TEXT    NOT NULL,  -- ModelSpec::to_string()
  segmentation_params_id  INTEGER REFERENCES segmentation_params(id),
  training_segments       INTEGER NOT NULL CHECK (training_segments >= 0),
  training_set_sha256     TEXT    NOT NULL CHECK (length(training_set_sha256) = 64),
  feature_mean            BLOB    NOT NULL,  -- float64 little endian, one per input feature
  feature_stddev          BLOB    NOT NULL,
  rbm                     BLOB,              -- Rbm::serialize(), NULL without an RBM
  rbm_sha256              TEXT    CHECK (rbm_sha256 IS NULL OR length(rbm_sha256) = 64),
  rbm_final_error         REAL
);

CREATE TABLE metric (
  model_id         INTEGER NOT NULL REFERENCES model(id) ON DELETE CASCADE,
  phase            TEXT    NOT NULL CHECK (phase IN ('P1', 'P2', 'P3', 'P4', 'P5', 'motion', 'hold')),
  weights          BLOB    NOT NULL,  -- serialize_metric()
  weights_sha256   TEXT    NOT NULL CHECK (length(weights_sha256) = 64),
  dimension        INTEGER NOT NULL CHECK (dimension >= 1),
  nonzero_weights  INTEGER NOT NULL CHECK (nonzero_weights >= 0),
  c                REAL    NOT NULL,
  triplets         INTEGER NOT NULL,
  violated         INTEGER NOT NULL,
  objective        REAL    NOT NULL,
  duality_gap      REAL    NOT NULL,
  iterations       INTEGER NOT NULL,
  converged        INTEGER NOT NULL CHECK (converged IN (0, 1)),
  PRIMARY KEY (model_id, phase)
) WITHOUT ROWID;

CREATE TABLE phase_index (
  model_id       INTEGER NOT NULL REFERENCES model(id) ON DELETE CASCADE,
  phase          TEXT    NOT NULL,
  header_path    TEXT    NOT NULL,  -- the .mdbidx file
  points         INTEGER NOT NULL CHECK (points >= 0),
  dimension      INTEGER NOT NULL CHECK (dimension >= 1),
  algorithm      TEXT    NOT NULL,
  header_sha256  TEXT    NOT NULL CHECK (length(header_sha256) = 64),
  built_at       TEXT    NOT NULL,
  PRIMARY KEY (model_id, phase)
) WITHOUT ROWID;

CREATE TABLE evaluation (
  id                  INTEGER PRIMARY KEY AUTOINCREMENT,
  created_at          TEXT    NOT NULL,
  protocol            TEXT    NOT NULL,  -- loo, loto, fingers
  configuration       TEXT    NOT NULL,  -- full, no-rbm, jorg2012, euclidean, ...
  spec                TEXT    NOT NULL,  -- ModelSpec::to_string() of the configuration
  dataset_sha256      TEXT    NOT NULL,
  segments            INTEGER NOT NULL,
  accuracy            REAL,
  take_vote_accuracy  REAL,
  result_json         TEXT    NOT NULL,
  model_id            INTEGER REFERENCES model(id) ON DELETE SET NULL
);

-- Models with their metric summary, newest first.
CREATE VIEW model_overview AS
  SELECT model.id AS model_id, model.created_at, model.source, model.training_segments,
         model.rbm IS NOT NULL AS has_rbm, model.rbm_final_error,
         (SELECT group_concat(phase || ':' || nonzero_weights || '/' || dimension, ' ')
            FROM metric WHERE metric.model_id = model.id) AS nonzero_weights_per_phase,
         model.spec
  FROM model ORDER BY model.id DESC;
