-- motiondb store, schema version 8: instance_calibration, what a typical whole-gesture alignment
-- cost is in this store under one model, written by `motiondb index` after the model's indices.
-- Up to 64 of the store's takes, evenly spread over their ids, are queried body-only against the
-- others; each of their gesture instances that finds a repeat (a match of its own gesture where the
-- take is labelled, any match where it is not) keeps the repeat's alignment cost, and median_cost
-- is the median of those. A query's instance match is played along its alignment when its cost is
-- near this median (finger_plan.h): a store whose gestures repeat has low costs between repeats; a
-- single conversational take or a library of one capture per gesture has no median, and its
-- fingers come from segments alone.
-- doc/schema.md describes every column. Never edit this file once released: add 0009_....sql.

CREATE TABLE instance_calibration (
  model_id       INTEGER PRIMARY KEY REFERENCES model(id) ON DELETE CASCADE,
  takes_queried  INTEGER NOT NULL CHECK (takes_queried >= 0),
  instances      INTEGER NOT NULL CHECK (instances >= 0),
  median_cost    REAL    CHECK (median_cost IS NULL OR median_cost > 0),
  computed_at    TEXT    NOT NULL,
  CHECK ((instances = 0) = (median_cost IS NULL))
);
