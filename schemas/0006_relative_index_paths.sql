-- motiondb store, schema version 6: phase_index.header_path is relative to the store's index
-- folder, "<store file>.indices" beside the store file, so that a store copied or moved together
-- with that folder answers from its own files and a copy never reads another store's. A header
-- in that folder is recorded as its file name; one elsewhere (`motiondb index --index DIR`) as its
-- path from that folder ("../elsewhere/model_3_phase_P1.mdbidx"). doc/schema.md describes every
-- column. Never edit this file once released: add 0007_....sql instead.
--
-- Rows written before recorded absolute paths. motiondb_relative_index_path(), a function the
-- library defines on its own connections, rewrites each: a header in a folder named "*.indices"
-- (the default index folder of the store that wrote it, moved or copied with this store since)
-- becomes its file name; any other, its path relative to this store's index folder.

CREATE TABLE phase_index_relative (
  model_id       INTEGER NOT NULL REFERENCES model(id) ON DELETE CASCADE,
  phase          TEXT    NOT NULL,
  header_path    TEXT    NOT NULL CHECK (header_path <> '' AND substr(header_path, 1, 1) <> '/'),
  points         INTEGER NOT NULL CHECK (points >= 0),
  dimension      INTEGER NOT NULL CHECK (dimension >= 1),
  algorithm      TEXT    NOT NULL,
  header_sha256  TEXT    NOT NULL CHECK (length(header_sha256) = 64),
  built_at       TEXT    NOT NULL,
  PRIMARY KEY (model_id, phase)
) WITHOUT ROWID;

INSERT INTO phase_index_relative
  SELECT model_id, phase,
         CASE WHEN substr(header_path, 1, 1) = '/' THEN motiondb_relative_index_path(header_path)
              ELSE header_path END,
         points, dimension, algorithm, header_sha256, built_at
  FROM phase_index;

DROP TABLE phase_index;
ALTER TABLE phase_index_relative RENAME TO phase_index;
