-- motiondb store, schema version 5: how each phase's metric was chosen. The metric learns from
-- target-neighbour triplets (targets = k, their number per reference; 0 for other triplets) and
-- C and k may be chosen by inner cross-validation over the training takes (selection: one line,
-- e.g. "inner-cv 3 folds over 21 candidates: C=0.001 k=3 accuracy 0.91 (prior 0.88)"; '' when
-- they were given). doc/schema.md describes every column. Never edit this file once released: add
-- 0006_....sql instead.

ALTER TABLE metric ADD COLUMN targets INTEGER NOT NULL DEFAULT 0 CHECK (targets >= 0);
ALTER TABLE metric ADD COLUMN selection TEXT NOT NULL DEFAULT '';

-- Models with their metric summary, newest first; chosen_per_phase lists C and k per phase
-- ('prior': no triplet was used, the weights are the prior's).
DROP VIEW model_overview;
CREATE VIEW model_overview AS
  SELECT model.id AS model_id, model.created_at, model.source, model.training_segments,
         model.rbm IS NOT NULL AS has_rbm, model.rbm_final_error,
         (SELECT group_concat(phase || ':' || nonzero_weights || '/' || dimension, ' ')
            FROM metric WHERE metric.model_id = model.id) AS nonzero_weights_per_phase,
         (SELECT group_concat(phase || ':' ||
                              CASE WHEN triplets = 0 THEN 'prior' ELSE 'C=' || printf('%g', c) END ||
                              CASE WHEN targets > 0 THEN ',k=' || targets ELSE '' END, ' ')
            FROM metric WHERE metric.model_id = model.id) AS chosen_per_phase,
         model.spec
  FROM model ORDER BY model.id DESC;
