-- motiondb store, schema version 1: import sessions, skeletons with their joints and rig roles,
-- takes and their channel matrices. doc/schema.md is the normative description of every column.
-- Applied by Store::open inside one transaction, which then sets PRAGMA user_version = 1.
-- Never edit this file once released: add 0002_....sql instead.

CREATE TABLE schema_migration (
  version     INTEGER PRIMARY KEY CHECK (version >= 1),
  name        TEXT    NOT NULL,
  sha256      TEXT    NOT NULL CHECK (length(sha256) = 64),
  applied_at  TEXT    NOT NULL
);

CREATE TABLE import_session (
  id            INTEGER PRIMARY KEY AUTOINCREMENT,
  started_at    TEXT    NOT NULL,
  tool_version  TEXT    NOT NULL,
  command_line  TEXT    NOT NULL
);

CREATE TABLE skeleton (
  id               INTEGER PRIMARY KEY AUTOINCREMENT,
  name             TEXT    NOT NULL,
  joint_count      INTEGER NOT NULL CHECK (joint_count >= 1),
  channel_count    INTEGER NOT NULL CHECK (channel_count >= 0),
  metres_per_unit  REAL    NOT NULL CHECK (metres_per_unit > 0),
  has_fingers      INTEGER NOT NULL CHECK (has_fingers IN (0, 1)),
  sha256           TEXT    NOT NULL UNIQUE CHECK (length(sha256) = 64)
);

CREATE TABLE joint (
  skeleton_id    INTEGER NOT NULL REFERENCES skeleton(id) ON DELETE CASCADE,
  idx            INTEGER NOT NULL CHECK (idx >= 0),
  name           TEXT    NOT NULL,
  parent         INTEGER NOT NULL CHECK (parent >= -1 AND parent < idx),
  offset_x       REAL    NOT NULL,
  offset_y       REAL    NOT NULL,
  offset_z       REAL    NOT NULL,
  axis_w         REAL    NOT NULL,
  axis_x         REAL    NOT NULL,
  axis_y         REAL    NOT NULL,
  axis_z         REAL    NOT NULL,
  channels       TEXT    NOT NULL,
  first_channel  INTEGER NOT NULL CHECK (first_channel >= 0),
  end_site       INTEGER NOT NULL CHECK (end_site IN (0, 1)),
  role           TEXT    CHECK (role IS NULL OR role <> ''),
  PRIMARY KEY (skeleton_id, idx)
) WITHOUT ROWID;

CREATE TABLE take (
  id               INTEGER PRIMARY KEY AUTOINCREMENT,
  session_id       INTEGER NOT NULL REFERENCES import_session(id),
  source_path      TEXT    NOT NULL,
  name             TEXT    NOT NULL,
  sha256           TEXT    NOT NULL UNIQUE CHECK (length(sha256) = 64),
  format           TEXT    NOT NULL CHECK (format IN ('bvh', 'amc')),
  skeleton_source  TEXT,
  frame_time       REAL    NOT NULL CHECK (frame_time > 0),
  frame_count      INTEGER NOT NULL CHECK (frame_count >= 0),
  gesture          TEXT    CHECK (gesture IS NULL OR gesture <> ''),
  has_fingers      INTEGER NOT NULL CHECK (has_fingers IN (0, 1)),
  skeleton_id      INTEGER NOT NULL REFERENCES skeleton(id)
);
CREATE INDEX take_by_skeleton ON take(skeleton_id);
CREATE INDEX take_by_gesture ON take(gesture);
CREATE INDEX take_by_session ON take(session_id);

CREATE TABLE take_channels (
  take_id  INTEGER PRIMARY KEY REFERENCES take(id) ON DELETE CASCADE,
  data     BLOB    NOT NULL CHECK (length(data) % 8 = 0)
);

-- For people auditing with SQL: takes with their skeleton, duration and label.
CREATE VIEW take_overview AS
  SELECT take.id AS take_id, take.name, take.format, take.gesture, take.frame_count,
         take.frame_count * take.frame_time AS duration_s, take.has_fingers,
         skeleton.id AS skeleton_id, skeleton.name AS skeleton_name, take.source_path
  FROM take JOIN skeleton ON skeleton.id = take.skeleton_id;

-- Gesture label counts; unlabelled takes appear under NULL.
CREATE VIEW gesture_count AS
  SELECT gesture, count(*) AS takes, sum(frame_count) AS frames,
         sum(frame_count * frame_time) AS duration_s
  FROM take GROUP BY gesture;
