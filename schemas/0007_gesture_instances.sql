-- motiondb store, schema version 7: gesture instances and the segmentation audit (issue 25). A
-- gesture instance is the stretch of a take from a hand leaving rest to its return (both hands
-- when their stretches overlap): the unit whole-gesture matching compares. Each segment records
-- how many of its frames lie in a rest, which segmentation_audit counts where the phase says the
-- wrist moves. doc/schema.md describes every column. Never edit this file once released: add
-- 0008_....sql instead.

-- Frames of the segment inside a rest (at least 1 s with the smoothed wrist speed under
-- static_speed, kAuditRestSeconds); NULL for segments written before version 7.
ALTER TABLE segment ADD COLUMN rest_frames INTEGER CHECK (rest_frames IS NULL OR rest_frames >= 0);

CREATE TABLE gesture_instance (
  id           INTEGER PRIMARY KEY AUTOINCREMENT,
  take_id      INTEGER NOT NULL REFERENCES take(id) ON DELETE CASCADE,
  params_id    INTEGER NOT NULL REFERENCES segmentation_params(id),
  hands        TEXT    NOT NULL CHECK (hands IN ('left', 'right', 'both')),
  first_frame  INTEGER NOT NULL CHECK (first_frame >= 0),
  last_frame   INTEGER NOT NULL CHECK (last_frame >= first_frame),
  gesture      TEXT    CHECK (gesture IS NULL OR gesture <> ''),
  segments     INTEGER NOT NULL CHECK (segments >= 1)
);
CREATE INDEX gesture_instance_by_take ON gesture_instance(take_id);

INSERT INTO audit_threshold VALUES
  ('long_segment_s', 5.0, 'moving segments longer than this many seconds are suspicious');

-- Instances with names instead of ids.
CREATE VIEW gesture_instance_overview AS
  SELECT i.id AS instance_id, take.name AS take, i.hands, i.gesture, i.first_frame, i.last_frame,
         i.last_frame - i.first_frame + 1 AS frames,
         (i.last_frame - i.first_frame + 1) * take.frame_time AS seconds,
         i.first_frame * take.frame_time AS start_s, i.segments, take.id AS take_id
  FROM gesture_instance AS i JOIN take ON take.id = i.take_id;

-- Per take and hand of the five-phase segmentation: resting frames inside moving phases, segments
-- longer than long_segment_s, segments at the minimum length (min_segment_seconds of their
-- settings, at least 2 frames), and segments written before the audit existed.
CREATE VIEW segmentation_audit AS
  SELECT take.id AS take_id, take.name AS take, s.hand, count(*) AS segments,
         sum(s.phase <> 'P3') AS moving_segments,
         sum(CASE WHEN s.phase <> 'P3' THEN coalesce(s.rest_frames, 0) ELSE 0 END)
           AS resting_frames_moving,
         sum((s.last_frame - s.first_frame + 1) * take.frame_time >
             (SELECT value FROM audit_threshold WHERE name = 'long_segment_s')) AS long_segments,
         sum(s.last_frame - s.first_frame + 1 <=
             max(2, round(CAST(substr(p.settings, instr(p.settings, 'min_segment_seconds=') + 20)
                               AS REAL) / take.frame_time))) AS minimum_length_segments,
         sum(s.rest_frames IS NULL) AS unaudited_segments
  FROM segment AS s JOIN take ON take.id = s.take_id
       JOIN segmentation_params AS p ON p.id = s.params_id
  WHERE s.scheme = 'five_phase'
  GROUP BY take.id, s.hand;

-- Segments that look wrong, with the first reason that applies: too short, unlabelled, a phase
-- that disagrees with its own d/u end values, a moving phase over a rest, a moving segment longer
-- than long_segment_s, a P3 that is not a rest whose wrist distance changes.
DROP VIEW suspicious_segment;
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
           WHEN o.scheme = 'five_phase' AND o.phase <> 'P3' AND o.rest_frames > 0
             THEN 'moving phase over resting frames'
           WHEN o.scheme = 'five_phase' AND o.phase <> 'P3' AND o.seconds >
                (SELECT value FROM audit_threshold WHERE name = 'long_segment_s')
             THEN 'long'
           WHEN o.phase = 'P3' AND coalesce(o.rest_frames, 0) * 2 < o.frames AND
                abs(o.d_last - o.d_first) >
                (SELECT value FROM audit_threshold WHERE name = 'p3_distance_change')
             THEN 'P3 but the wrist distance changes'
         END AS reason
  FROM (SELECT segment_overview.*, segment.rest_frames
        FROM segment_overview JOIN segment ON segment.id = segment_overview.segment_id) AS o
  WHERE reason IS NOT NULL;
