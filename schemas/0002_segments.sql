-- motiondb store, schema version 2: segments of each take and hand (five-phase and two-phase
-- schemes), the segmentation settings that produced them, the 69 features of every segment, and
-- views for auditing labels and phases with plain SQL. doc/schema.md describes every column.
-- Never edit this file once released: add 0003_....sql instead.

-- One row per distinct SegmentationOptions::to_string() ever used.
CREATE TABLE segmentation_params (
  id          INTEGER PRIMARY KEY AUTOINCREMENT,
  settings    TEXT    NOT NULL UNIQUE,
  created_at  TEXT    NOT NULL
);

CREATE TABLE segment (
  id           INTEGER PRIMARY KEY AUTOINCREMENT,
  take_id      INTEGER NOT NULL REFERENCES take(id) ON DELETE CASCADE,
  params_id    INTEGER NOT NULL REFERENCES segmentation_params(id),
  scheme       TEXT    NOT NULL CHECK (scheme IN ('five_phase', 'two_phase')),
  hand         TEXT    NOT NULL CHECK (hand IN ('left', 'right')),
  ordinal      INTEGER NOT NULL CHECK (ordinal >= 0),
  first_frame  INTEGER NOT NULL CHECK (first_frame >= 0),
  last_frame   INTEGER NOT NULL CHECK (last_frame >= first_frame),
  phase        TEXT    NOT NULL CHECK (phase IN ('P1', 'P2', 'P3', 'P4', 'P5', 'motion', 'hold')),
  gesture      TEXT    CHECK (gesture IS NULL OR gesture <> ''),
  d_first      REAL    NOT NULL,
  d_last       REAL    NOT NULL,
  u_first      REAL    NOT NULL,
  u_last       REAL    NOT NULL,
  UNIQUE (take_id, scheme, hand, ordinal)
);
CREATE INDEX segment_by_phase ON segment(scheme, phase);

-- The 69 features (doc/features.md): idx 0..68 is the paper's f_1..f_69.
CREATE TABLE feature_def (
  idx         INTEGER PRIMARY KEY CHECK (idx >= 0),
  name        TEXT    NOT NULL UNIQUE,
  unit        TEXT    NOT NULL,
  definition  TEXT    NOT NULL
);

-- One row per segment, one column per feature (named as feature_def.name).
CREATE TABLE segment_features (
  segment_id  INTEGER PRIMARY KEY REFERENCES segment(id) ON DELETE CASCADE,
  wrist_path_length                        REAL NOT NULL,
  elbow_path_length                        REAL NOT NULL,
  shoulder_path_length                     REAL NOT NULL,
  wrist_orientation_distance               REAL NOT NULL,
  elbow_orientation_distance               REAL NOT NULL,
  shoulder_orientation_distance            REAL NOT NULL,
  wrist_mean_rotation                      REAL NOT NULL,
  elbow_mean_rotation                      REAL NOT NULL,
  shoulder_mean_rotation                   REAL NOT NULL,
  wrist_mean_speed                         REAL NOT NULL,
  wrist_speed_distance                     REAL NOT NULL,
  wrist_mean_acceleration                  REAL NOT NULL,
  wrist_acceleration_distance              REAL NOT NULL,
  wrist_mean_angular_speed                 REAL NOT NULL,
  wrist_angular_speed_distance             REAL NOT NULL,
  wrist_mean_angular_acceleration          REAL NOT NULL,
  wrist_angular_acceleration_distance      REAL NOT NULL,
  wrist_spatial_extent                     REAL NOT NULL,
  wrist_orientation_extent                 REAL NOT NULL,
  wrist_mean_curvature                     REAL NOT NULL,
  wrist_curvature_distance                 REAL NOT NULL,
  wrist_mean_height                        REAL NOT NULL,
  wrist_height_distance                    REAL NOT NULL,
  sq_wrist_path_length                     REAL NOT NULL,
  sq_elbow_path_length                     REAL NOT NULL,
  sq_shoulder_path_length                  REAL NOT NULL,
  sq_wrist_orientation_distance            REAL NOT NULL,
  sq_elbow_orientation_distance            REAL NOT NULL,
  sq_shoulder_orientation_distance         REAL NOT NULL,
  sq_wrist_mean_rotation                   REAL NOT NULL,
  sq_elbow_mean_rotation                   REAL NOT NULL,
  sq_shoulder_mean_rotation                REAL NOT NULL,
  sq_wrist_mean_speed                      REAL NOT NULL,
  sq_wrist_speed_distance                  REAL NOT NULL,
  sq_wrist_mean_acceleration               REAL NOT NULL,
  sq_wrist_acceleration_distance           REAL NOT NULL,
  sq_wrist_mean_angular_speed              REAL NOT NULL,
  sq_wrist_angular_speed_distance          REAL NOT NULL,
  sq_wrist_mean_angular_acceleration       REAL NOT NULL,
  sq_wrist_angular_acceleration_distance   REAL NOT NULL,
  sq_wrist_spatial_extent                  REAL NOT NULL,
  sq_wrist_orientation_extent              REAL NOT NULL,
  sq_wrist_mean_curvature                  REAL NOT NULL,
  sq_wrist_curvature_distance              REAL NOT NULL,
  sq_wrist_mean_height                     REAL NOT NULL,
  sq_wrist_height_distance                 REAL NOT NULL,
  exp_wrist_path_length                    REAL NOT NULL,
  exp_elbow_path_length                    REAL NOT NULL,
  exp_shoulder_path_length                 REAL NOT NULL,
  exp_wrist_orientation_distance           REAL NOT NULL,
  exp_elbow_orientation_distance           REAL NOT NULL,
  exp_shoulder_orientation_distance        REAL NOT NULL,
  exp_wrist_mean_rotation                  REAL NOT NULL,
  exp_elbow_mean_rotation                  REAL NOT NULL,
  exp_shoulder_mean_rotation               REAL NOT NULL,
  exp_wrist_mean_speed                     REAL NOT NULL,
  exp_wrist_speed_distance                 REAL NOT NULL,
  exp_wrist_mean_acceleration              REAL NOT NULL,
  exp_wrist_acceleration_distance          REAL NOT NULL,
  exp_wrist_mean_angular_speed             REAL NOT NULL,
  exp_wrist_angular_speed_distance         REAL NOT NULL,
  exp_wrist_mean_angular_acceleration      REAL NOT NULL,
  exp_wrist_angular_acceleration_distance  REAL NOT NULL,
  exp_wrist_spatial_extent                 REAL NOT NULL,
  exp_wrist_orientation_extent             REAL NOT NULL,
  exp_wrist_mean_curvature                 REAL NOT NULL,
  exp_wrist_curvature_distance             REAL NOT NULL,
  exp_wrist_mean_height                    REAL NOT NULL,
  exp_wrist_height_distance                REAL NOT NULL
);

-- Thresholds the audit views use; change them with UPDATE audit_threshold SET value = ...
CREATE TABLE audit_threshold (
  name         TEXT PRIMARY KEY,
  value        REAL NOT NULL,
  description  TEXT NOT NULL
) WITHOUT ROWID;
INSERT INTO audit_threshold VALUES
  ('short_segment_s', 0.2, 'segments shorter than this many seconds are suspicious'),
  ('p3_distance_change', 0.05, 'a P3 (static) segment whose wrist distance changes more than this (arm lengths) is suspicious');

-- Segments with names instead of ids: take, hand, phase, gesture, frames and seconds.
CREATE VIEW segment_overview AS
  SELECT segment.id AS segment_id, take.name AS take, segment.hand, segment.scheme, segment.phase,
         segment.gesture, segment.first_frame, segment.last_frame,
         segment.last_frame - segment.first_frame + 1 AS frames,
         (segment.last_frame - segment.first_frame + 1) * take.frame_time AS seconds,
         segment.first_frame * take.frame_time AS start_s,
         segment.d_first, segment.d_last, segment.u_first, segment.u_last, take.id AS take_id
  FROM segment JOIN take ON take.id = segment.take_id;

-- Five-phase segment counts per gesture (NULL: unlabelled) and phase.
CREATE VIEW gesture_phase_count AS
  SELECT gesture,
         sum(phase = 'P1') AS P1, sum(phase = 'P2') AS P2, sum(phase = 'P3') AS P3,
         sum(phase = 'P4') AS P4, sum(phase = 'P5') AS P5, count(*) AS total
  FROM segment WHERE scheme = 'five_phase' GROUP BY gesture;

-- Segments that look wrong, with the reason: too short, unlabelled, or a phase that disagrees
-- with the segment's own d/u end values.
CREATE VIEW suspicious_segment AS
  SELECT o.segment_id, o.take, o.hand, o.scheme, o.phase, o.gesture, o.frames, o.seconds,
         CASE
           WHEN o.seconds < (SELECT value FROM audit_threshold WHERE name = 'short_segment_s')
             THEN 'short'
           WHEN o.gesture IS NULL THEN 'unlabelled'
           WHEN o.phase = 'P1' AND NOT (o.d_last > o.d_first AND o.u_last >= o.u_first)
             THEN 'P1 but d or u does not rise'
           WHEN o.phase = 'P2' AND NOT (o.d_last > o.d_first AND o.u_last < o.u_first)
             THEN 'P2 but d does not rise or u does not fall'
           WHEN o.phase = 'P4' AND NOT (o.d_last <= o.d_first AND o.u_last >= o.u_first)
             THEN 'P4 but d does not fall or u does not rise'
           WHEN o.phase = 'P5' AND NOT (o.d_last <= o.d_first AND o.u_last < o.u_first)
             THEN 'P5 but d or u does not fall'
           WHEN o.phase = 'P3' AND abs(o.d_last - o.d_first) >
                (SELECT value FROM audit_threshold WHERE name = 'p3_distance_change')
             THEN 'P3 but the wrist distance changes'
         END AS reason
  FROM segment_overview AS o
  WHERE reason IS NOT NULL;

-- Per take and hand, each of P1..P5 that its five-phase segmentation never produced.
CREATE VIEW take_missing_phase AS
  WITH phases(phase) AS (VALUES ('P1'), ('P2'), ('P3'), ('P4'), ('P5')),
       hands AS (SELECT DISTINCT take_id, hand FROM segment WHERE scheme = 'five_phase')
  SELECT take.id AS take_id, take.name AS take, hands.hand, phases.phase AS missing_phase,
         take.gesture
  FROM hands JOIN take ON take.id = hands.take_id CROSS JOIN phases
  WHERE NOT EXISTS (SELECT 1 FROM segment s WHERE s.take_id = hands.take_id AND s.hand = hands.hand
                    AND s.scheme = 'five_phase' AND s.phase = phases.phase);

-- The features as one row per segment and feature.
CREATE VIEW segment_feature AS
  SELECT segment_id, 0 AS idx, 'wrist_path_length' AS name, wrist_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 1 AS idx, 'elbow_path_length' AS name, elbow_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 2 AS idx, 'shoulder_path_length' AS name, shoulder_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 3 AS idx, 'wrist_orientation_distance' AS name, wrist_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 4 AS idx, 'elbow_orientation_distance' AS name, elbow_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 5 AS idx, 'shoulder_orientation_distance' AS name, shoulder_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 6 AS idx, 'wrist_mean_rotation' AS name, wrist_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 7 AS idx, 'elbow_mean_rotation' AS name, elbow_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 8 AS idx, 'shoulder_mean_rotation' AS name, shoulder_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 9 AS idx, 'wrist_mean_speed' AS name, wrist_mean_speed AS value FROM segment_features
  UNION ALL SELECT segment_id, 10 AS idx, 'wrist_speed_distance' AS name, wrist_speed_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 11 AS idx, 'wrist_mean_acceleration' AS name, wrist_mean_acceleration AS value FROM segment_features
  UNION ALL SELECT segment_id, 12 AS idx, 'wrist_acceleration_distance' AS name, wrist_acceleration_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 13 AS idx, 'wrist_mean_angular_speed' AS name, wrist_mean_angular_speed AS value FROM segment_features
  UNION ALL SELECT segment_id, 14 AS idx, 'wrist_angular_speed_distance' AS name, wrist_angular_speed_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 15 AS idx, 'wrist_mean_angular_acceleration' AS name, wrist_mean_angular_acceleration AS value FROM segment_features
  UNION ALL SELECT segment_id, 16 AS idx, 'wrist_angular_acceleration_distance' AS name, wrist_angular_acceleration_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 17 AS idx, 'wrist_spatial_extent' AS name, wrist_spatial_extent AS value FROM segment_features
  UNION ALL SELECT segment_id, 18 AS idx, 'wrist_orientation_extent' AS name, wrist_orientation_extent AS value FROM segment_features
  UNION ALL SELECT segment_id, 19 AS idx, 'wrist_mean_curvature' AS name, wrist_mean_curvature AS value FROM segment_features
  UNION ALL SELECT segment_id, 20 AS idx, 'wrist_curvature_distance' AS name, wrist_curvature_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 21 AS idx, 'wrist_mean_height' AS name, wrist_mean_height AS value FROM segment_features
  UNION ALL SELECT segment_id, 22 AS idx, 'wrist_height_distance' AS name, wrist_height_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 23 AS idx, 'sq_wrist_path_length' AS name, sq_wrist_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 24 AS idx, 'sq_elbow_path_length' AS name, sq_elbow_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 25 AS idx, 'sq_shoulder_path_length' AS name, sq_shoulder_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 26 AS idx, 'sq_wrist_orientation_distance' AS name, sq_wrist_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 27 AS idx, 'sq_elbow_orientation_distance' AS name, sq_elbow_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 28 AS idx, 'sq_shoulder_orientation_distance' AS name, sq_shoulder_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 29 AS idx, 'sq_wrist_mean_rotation' AS name, sq_wrist_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 30 AS idx, 'sq_elbow_mean_rotation' AS name, sq_elbow_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 31 AS idx, 'sq_shoulder_mean_rotation' AS name, sq_shoulder_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 32 AS idx, 'sq_wrist_mean_speed' AS name, sq_wrist_mean_speed AS value FROM segment_features
  UNION ALL SELECT segment_id, 33 AS idx, 'sq_wrist_speed_distance' AS name, sq_wrist_speed_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 34 AS idx, 'sq_wrist_mean_acceleration' AS name, sq_wrist_mean_acceleration AS value FROM segment_features
  UNION ALL SELECT segment_id, 35 AS idx, 'sq_wrist_acceleration_distance' AS name, sq_wrist_acceleration_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 36 AS idx, 'sq_wrist_mean_angular_speed' AS name, sq_wrist_mean_angular_speed AS value FROM segment_features
  UNION ALL SELECT segment_id, 37 AS idx, 'sq_wrist_angular_speed_distance' AS name, sq_wrist_angular_speed_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 38 AS idx, 'sq_wrist_mean_angular_acceleration' AS name, sq_wrist_mean_angular_acceleration AS value FROM segment_features
  UNION ALL SELECT segment_id, 39 AS idx, 'sq_wrist_angular_acceleration_distance' AS name, sq_wrist_angular_acceleration_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 40 AS idx, 'sq_wrist_spatial_extent' AS name, sq_wrist_spatial_extent AS value FROM segment_features
  UNION ALL SELECT segment_id, 41 AS idx, 'sq_wrist_orientation_extent' AS name, sq_wrist_orientation_extent AS value FROM segment_features
  UNION ALL SELECT segment_id, 42 AS idx, 'sq_wrist_mean_curvature' AS name, sq_wrist_mean_curvature AS value FROM segment_features
  UNION ALL SELECT segment_id, 43 AS idx, 'sq_wrist_curvature_distance' AS name, sq_wrist_curvature_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 44 AS idx, 'sq_wrist_mean_height' AS name, sq_wrist_mean_height AS value FROM segment_features
  UNION ALL SELECT segment_id, 45 AS idx, 'sq_wrist_height_distance' AS name, sq_wrist_height_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 46 AS idx, 'exp_wrist_path_length' AS name, exp_wrist_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 47 AS idx, 'exp_elbow_path_length' AS name, exp_elbow_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 48 AS idx, 'exp_shoulder_path_length' AS name, exp_shoulder_path_length AS value FROM segment_features
  UNION ALL SELECT segment_id, 49 AS idx, 'exp_wrist_orientation_distance' AS name, exp_wrist_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 50 AS idx, 'exp_elbow_orientation_distance' AS name, exp_elbow_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 51 AS idx, 'exp_shoulder_orientation_distance' AS name, exp_shoulder_orientation_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 52 AS idx, 'exp_wrist_mean_rotation' AS name, exp_wrist_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 53 AS idx, 'exp_elbow_mean_rotation' AS name, exp_elbow_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 54 AS idx, 'exp_shoulder_mean_rotation' AS name, exp_shoulder_mean_rotation AS value FROM segment_features
  UNION ALL SELECT segment_id, 55 AS idx, 'exp_wrist_mean_speed' AS name, exp_wrist_mean_speed AS value FROM segment_features
  UNION ALL SELECT segment_id, 56 AS idx, 'exp_wrist_speed_distance' AS name, exp_wrist_speed_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 57 AS idx, 'exp_wrist_mean_acceleration' AS name, exp_wrist_mean_acceleration AS value FROM segment_features
  UNION ALL SELECT segment_id, 58 AS idx, 'exp_wrist_acceleration_distance' AS name, exp_wrist_acceleration_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 59 AS idx, 'exp_wrist_mean_angular_speed' AS name, exp_wrist_mean_angular_speed AS value FROM segment_features
  UNION ALL SELECT segment_id, 60 AS idx, 'exp_wrist_angular_speed_distance' AS name, exp_wrist_angular_speed_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 61 AS idx, 'exp_wrist_mean_angular_acceleration' AS name, exp_wrist_mean_angular_acceleration AS value FROM segment_features
  UNION ALL SELECT segment_id, 62 AS idx, 'exp_wrist_angular_acceleration_distance' AS name, exp_wrist_angular_acceleration_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 63 AS idx, 'exp_wrist_spatial_extent' AS name, exp_wrist_spatial_extent AS value FROM segment_features
  UNION ALL SELECT segment_id, 64 AS idx, 'exp_wrist_orientation_extent' AS name, exp_wrist_orientation_extent AS value FROM segment_features
  UNION ALL SELECT segment_id, 65 AS idx, 'exp_wrist_mean_curvature' AS name, exp_wrist_mean_curvature AS value FROM segment_features
  UNION ALL SELECT segment_id, 66 AS idx, 'exp_wrist_curvature_distance' AS name, exp_wrist_curvature_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 67 AS idx, 'exp_wrist_mean_height' AS name, exp_wrist_mean_height AS value FROM segment_features
  UNION ALL SELECT segment_id, 68 AS idx, 'exp_wrist_height_distance' AS name, exp_wrist_height_distance AS value FROM segment_features;
