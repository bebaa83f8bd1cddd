-- motiondb store, schema version 4: the feature families. feature_def gains the family of each
-- feature ('paper69' for the 69 of schema 2, 'context', 'wrist_pose'), segment_extra_features holds
-- the 64 features of the two new families per segment, and the segment_feature view lists all of
-- them. Segments stored before this migration have no segment_extra_features row until the store
-- is re-segmented (`motiondb segment`). doc/features.md defines every feature, doc/schema.md every
-- column. Never edit this file once released: add 0005_....sql instead.

ALTER TABLE feature_def ADD COLUMN family TEXT NOT NULL DEFAULT 'paper69'
  CHECK (family IN ('paper69', 'context', 'wrist_pose'));

-- One row per segment, one column per feature of the context (idx 69..105) and wrist_pose
-- (idx 106..132) families, named as feature_def.name.
CREATE TABLE segment_extra_features (
  segment_id  INTEGER PRIMARY KEY REFERENCES segment(id) ON DELETE CASCADE,
  ctx_other_wrist_path_length                     REAL NOT NULL,
  ctx_other_elbow_path_length                     REAL NOT NULL,
  ctx_other_shoulder_path_length                  REAL NOT NULL,
  ctx_other_wrist_orientation_distance            REAL NOT NULL,
  ctx_other_elbow_orientation_distance            REAL NOT NULL,
  ctx_other_shoulder_orientation_distance         REAL NOT NULL,
  ctx_other_wrist_mean_rotation                   REAL NOT NULL,
  ctx_other_elbow_mean_rotation                   REAL NOT NULL,
  ctx_other_shoulder_mean_rotation                REAL NOT NULL,
  ctx_other_wrist_mean_speed                      REAL NOT NULL,
  ctx_other_wrist_speed_distance                  REAL NOT NULL,
  ctx_other_wrist_mean_acceleration               REAL NOT NULL,
  ctx_other_wrist_acceleration_distance           REAL NOT NULL,
  ctx_other_wrist_mean_angular_speed              REAL NOT NULL,
  ctx_other_wrist_angular_speed_distance          REAL NOT NULL,
  ctx_other_wrist_mean_angular_acceleration       REAL NOT NULL,
  ctx_other_wrist_angular_acceleration_distance   REAL NOT NULL,
  ctx_other_wrist_spatial_extent                  REAL NOT NULL,
  ctx_other_wrist_orientation_extent              REAL NOT NULL,
  ctx_other_wrist_mean_curvature                  REAL NOT NULL,
  ctx_other_wrist_curvature_distance              REAL NOT NULL,
  ctx_other_wrist_mean_height                     REAL NOT NULL,
  ctx_other_wrist_height_distance                 REAL NOT NULL,
  ctx_self_wrist_path_length                      REAL NOT NULL,
  ctx_self_wrist_mean_height                      REAL NOT NULL,
  ctx_self_wrist_mean_lateral                     REAL NOT NULL,
  ctx_self_wrist_mean_forward                     REAL NOT NULL,
  ctx_self_wrist_displacement                     REAL NOT NULL,
  ctx_self_wrist_height_range                     REAL NOT NULL,
  ctx_self_wrist_lateral_range                    REAL NOT NULL,
  ctx_other_window_wrist_path_length              REAL NOT NULL,
  ctx_other_window_wrist_mean_height              REAL NOT NULL,
  ctx_other_window_wrist_mean_lateral             REAL NOT NULL,
  ctx_other_window_wrist_mean_forward             REAL NOT NULL,
  ctx_other_window_wrist_displacement             REAL NOT NULL,
  ctx_other_window_wrist_height_range             REAL NOT NULL,
  ctx_other_window_wrist_lateral_range            REAL NOT NULL,
  pose_first_wrist_lateral                        REAL NOT NULL,
  pose_first_wrist_height                         REAL NOT NULL,
  pose_first_wrist_forward                        REAL NOT NULL,
  pose_first_wrist_rot_x0                         REAL NOT NULL,
  pose_first_wrist_rot_y0                         REAL NOT NULL,
  pose_first_wrist_rot_z0                         REAL NOT NULL,
  pose_first_wrist_rot_x1                         REAL NOT NULL,
  pose_first_wrist_rot_y1                         REAL NOT NULL,
  pose_first_wrist_rot_z1                         REAL NOT NULL,
  pose_middle_wrist_lateral                       REAL NOT NULL,
  pose_middle_wrist_height                        REAL NOT NULL,
  pose_middle_wrist_forward                       REAL NOT NULL,
  pose_middle_wrist_rot_x0                        REAL NOT NULL,
  pose_middle_wrist_rot_y0                        REAL NOT NULL,
  pose_middle_wrist_rot_z0                        REAL NOT NULL,
  pose_middle_wrist_rot_x1                        REAL NOT NULL,
  pose_middle_wrist_rot_y1                        REAL NOT NULL,
  pose_middle_wrist_rot_z1                        REAL NOT NULL,
  pose_last_wrist_lateral                         REAL NOT NULL,
  pose_last_wrist_height                          REAL NOT NULL,
  pose_last_wrist_forward                         REAL NOT NULL,
  pose_last_wrist_rot_x0                          REAL NOT NULL,
  pose_last_wrist_rot_y0                          REAL NOT NULL,
  pose_last_wrist_rot_z0                          REAL NOT NULL,
  pose_last_wrist_rot_x1                          REAL NOT NULL,
  pose_last_wrist_rot_y1                          REAL NOT NULL,
  pose_last_wrist_rot_z1                          REAL NOT NULL
);

-- The features as one row per segment and feature: the 69 of every segment, then the 64 of the
-- segments that have them.
DROP VIEW segment_feature;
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
  UNION ALL SELECT segment_id, 68 AS idx, 'exp_wrist_height_distance' AS name, exp_wrist_height_distance AS value FROM segment_features
  UNION ALL SELECT segment_id, 69 AS idx, 'ctx_other_wrist_path_length' AS name, ctx_other_wrist_path_length AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 70 AS idx, 'ctx_other_elbow_path_length' AS name, ctx_other_elbow_path_length AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 71 AS idx, 'ctx_other_shoulder_path_length' AS name, ctx_other_shoulder_path_length AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 72 AS idx, 'ctx_other_wrist_orientation_distance' AS name, ctx_other_wrist_orientation_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 73 AS idx, 'ctx_other_elbow_orientation_distance' AS name, ctx_other_elbow_orientation_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 74 AS idx, 'ctx_other_shoulder_orientation_distance' AS name, ctx_other_shoulder_orientation_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 75 AS idx, 'ctx_other_wrist_mean_rotation' AS name, ctx_other_wrist_mean_rotation AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 76 AS idx, 'ctx_other_elbow_mean_rotation' AS name, ctx_other_elbow_mean_rotation AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 77 AS idx, 'ctx_other_shoulder_mean_rotation' AS name, ctx_other_shoulder_mean_rotation AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 78 AS idx, 'ctx_other_wrist_mean_speed' AS name, ctx_other_wrist_mean_speed AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 79 AS idx, 'ctx_other_wrist_speed_distance' AS name, ctx_other_wrist_speed_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 80 AS idx, 'ctx_other_wrist_mean_acceleration' AS name, ctx_other_wrist_mean_acceleration AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 81 AS idx, 'ctx_other_wrist_acceleration_distance' AS name, ctx_other_wrist_acceleration_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 82 AS idx, 'ctx_other_wrist_mean_angular_speed' AS name, ctx_other_wrist_mean_angular_speed AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 83 AS idx, 'ctx_other_wrist_angular_speed_distance' AS name, ctx_other_wrist_angular_speed_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 84 AS idx, 'ctx_other_wrist_mean_angular_acceleration' AS name, ctx_other_wrist_mean_angular_acceleration AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 85 AS idx, 'ctx_other_wrist_angular_acceleration_distance' AS name, ctx_other_wrist_angular_acceleration_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 86 AS idx, 'ctx_other_wrist_spatial_extent' AS name, ctx_other_wrist_spatial_extent AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 87 AS idx, 'ctx_other_wrist_orientation_extent' AS name, ctx_other_wrist_orientation_extent AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 88 AS idx, 'ctx_other_wrist_mean_curvature' AS name, ctx_other_wrist_mean_curvature AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 89 AS idx, 'ctx_other_wrist_curvature_distance' AS name, ctx_other_wrist_curvature_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 90 AS idx, 'ctx_other_wrist_mean_height' AS name, ctx_other_wrist_mean_height AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 91 AS idx, 'ctx_other_wrist_height_distance' AS name, ctx_other_wrist_height_distance AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 92 AS idx, 'ctx_self_wrist_path_length' AS name, ctx_self_wrist_path_length AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 93 AS idx, 'ctx_self_wrist_mean_height' AS name, ctx_self_wrist_mean_height AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 94 AS idx, 'ctx_self_wrist_mean_lateral' AS name, ctx_self_wrist_mean_lateral AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 95 AS idx, 'ctx_self_wrist_mean_forward' AS name, ctx_self_wrist_mean_forward AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 96 AS idx, 'ctx_self_wrist_displacement' AS name, ctx_self_wrist_displacement AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 97 AS idx, 'ctx_self_wrist_height_range' AS name, ctx_self_wrist_height_range AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 98 AS idx, 'ctx_self_wrist_lateral_range' AS name, ctx_self_wrist_lateral_range AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 99 AS idx, 'ctx_other_window_wrist_path_length' AS name, ctx_other_window_wrist_path_length AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 100 AS idx, 'ctx_other_window_wrist_mean_height' AS name, ctx_other_window_wrist_mean_height AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 101 AS idx, 'ctx_other_window_wrist_mean_lateral' AS name, ctx_other_window_wrist_mean_lateral AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 102 AS idx, 'ctx_other_window_wrist_mean_forward' AS name, ctx_other_window_wrist_mean_forward AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 103 AS idx, 'ctx_other_window_wrist_displacement' AS name, ctx_other_window_wrist_displacement AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 104 AS idx, 'ctx_other_window_wrist_height_range' AS name, ctx_other_window_wrist_height_range AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 105 AS idx, 'ctx_other_window_wrist_lateral_range' AS name, ctx_other_window_wrist_lateral_range AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 106 AS idx, 'pose_first_wrist_lateral' AS name, pose_first_wrist_lateral AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 107 AS idx, 'pose_first_wrist_height' AS name, pose_first_wrist_height AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 108 AS idx, 'pose_first_wrist_forward' AS name, pose_first_wrist_forward AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 109 AS idx, 'pose_first_wrist_rot_x0' AS name, pose_first_wrist_rot_x0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 110 AS idx, 'pose_first_wrist_rot_y0' AS name, pose_first_wrist_rot_y0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 111 AS idx, 'pose_first_wrist_rot_z0' AS name, pose_first_wrist_rot_z0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 112 AS idx, 'pose_first_wrist_rot_x1' AS name, pose_first_wrist_rot_x1 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 113 AS idx, 'pose_first_wrist_rot_y1' AS name, pose_first_wrist_rot_y1 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 114 AS idx, 'pose_first_wrist_rot_z1' AS name, pose_first_wrist_rot_z1 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 115 AS idx, 'pose_middle_wrist_lateral' AS name, pose_middle_wrist_lateral AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 116 AS idx, 'pose_middle_wrist_height' AS name, pose_middle_wrist_height AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 117 AS idx, 'pose_middle_wrist_forward' AS name, pose_middle_wrist_forward AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 118 AS idx, 'pose_middle_wrist_rot_x0' AS name, pose_middle_wrist_rot_x0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 119 AS idx, 'pose_middle_wrist_rot_y0' AS name, pose_middle_wrist_rot_y0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 120 AS idx, 'pose_middle_wrist_rot_z0' AS name, pose_middle_wrist_rot_z0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 121 AS idx, 'pose_middle_wrist_rot_x1' AS name, pose_middle_wrist_rot_x1 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 122 AS idx, 'pose_middle_wrist_rot_y1' AS name, pose_middle_wrist_rot_y1 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 123 AS idx, 'pose_middle_wrist_rot_z1' AS name, pose_middle_wrist_rot_z1 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 124 AS idx, 'pose_last_wrist_lateral' AS name, pose_last_wrist_lateral AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 125 AS idx, 'pose_last_wrist_height' AS name, pose_last_wrist_height AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 126 AS idx, 'pose_last_wrist_forward' AS name, pose_last_wrist_forward AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 127 AS idx, 'pose_last_wrist_rot_x0' AS name, pose_last_wrist_rot_x0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 128 AS idx, 'pose_last_wrist_rot_y0' AS name, pose_last_wrist_rot_y0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 129 AS idx, 'pose_last_wrist_rot_z0' AS name, pose_last_wrist_rot_z0 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 130 AS idx, 'pose_last_wrist_rot_x1' AS name, pose_last_wrist_rot_x1 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 131 AS idx, 'pose_last_wrist_rot_y1' AS name, pose_last_wrist_rot_y1 AS value FROM segment_extra_features
  UNION ALL SELECT segment_id, 132 AS idx, 'pose_last_wrist_rot_z1' AS name, pose_last_wrist_rot_z1 AS value FROM segment_extra_features;
