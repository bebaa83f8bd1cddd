# CLI tests of `motiondb evaluate` (uses motiondb_cli_test from import_cli.cmake).
motiondb_cli_test(evaluate_help "usage: motiondb evaluate --db FILE.*--any-hand.*configurations \\(--configurations LIST.*paper-hidden-only.*model spec keys.*exit=0"
                  evaluate --help)
motiondb_cli_test(evaluate_no_db "'--db' is required.*exit=2" evaluate --protocol loto)
motiondb_cli_test(evaluate_kfold_needs_folds "--protocol kfold needs --folds K.*exit=2"
                  evaluate --db usage.db --protocol kfold)
motiondb_cli_test(evaluate_folds_with_loo "--folds does not apply to --protocol loo.*exit=2"
                  evaluate --db usage.db --protocol loo --folds 5)
motiondb_cli_test(evaluate_bad_protocol "unknown protocol 'jackknife'.*exit=2"
                  evaluate --db usage.db --protocol jackknife)
motiondb_cli_test(evaluate_bad_configuration "unknown preset 'best' \\(full, paper, .*exit=2"
                  evaluate --db usage.db --configurations full,best)
motiondb_cli_test(evaluate_grid_needs_rbm "must use the RBM.*exit=2"
                  evaluate --db usage.db --configurations euclidean --grid)
motiondb_cli_test(evaluate_bad_epochs "--set epochs=0: epochs must be at least 1.*exit=2"
                  evaluate --db usage.db --set epochs=0)
motiondb_cli_test(evaluate_missing_store "nothere.db.*exit=1" evaluate --db nothere.db)

motiondb_cli_realdata_test(evaluate_realdata bandai1_gestures
  "rm -f eval.db* eval.svg && \"$0\" import --db eval.db --label-pattern '^dataset-\\d+_(.+?)_[^_]+_\\d+\\.bvh$' \"$d\"/bandai1_gestures/*.bvh >/dev/null && \"$0\" evaluate --db eval.db --configurations euclidean,jorg2012 --format json --svg eval.svg && grep -c 'class=\"cell\"' eval.svg"
  "\\{\"protocol\":\"loto\",\"configurations\":\\[\\{\"name\":\"euclidean\".*\"name\":\"jorg2012\".*\"settings\":.*\"data\":.*\n36\nexit=0")

# Leave-one-style-out: --protocol groups needs a pattern with a capture group; every Bandai take
# name matches '_([a-z-]+)_[0-9]+$' (its style), one fold per style.
motiondb_cli_test(evaluate_groups_needs_pattern "--protocol groups needs --group-pattern RE.*exit=2"
                  evaluate --db usage.db --protocol groups)
motiondb_cli_test(evaluate_fingers_is_its_own_command
                  "finger accuracy is `motiondb evaluate-fingers`.*exit=2"
                  evaluate --db usage.db --protocol fingers)
motiondb_cli_test(evaluate_bad_k_grid "--set k_grid=1.5: setting 'k_grid' needs whole numbers.*exit=2"
                  evaluate --db usage.db --set k_grid=1.5)
motiondb_cli_realdata_test(evaluate_groups_realdata bandai1_gestures
  "rm -f groups.db* && \"$0\" import --db groups.db --label-pattern '^dataset-\\d+_(.+?)_[^_]+_\\d+\\.bvh$' \"$d\"/bandai1_gestures/*.bvh >/dev/null && \"$0\" evaluate --db groups.db --protocol groups --group-pattern '_([a-z-]+)_[0-9]+$' --configurations euclidean-extended,jorg2012 --format json --no-record"
  "\\{\"protocol\":\"groups\",\"configurations\":\\[\\{\"name\":\"euclidean-extended\".*\"folds\":10,.*\"group_pattern\":\"_\\(\\[a-z-\\]\\+\\)_\\[0-9\\]\\+\\$\".*\"name\":\"jorg2012\".*exit=0")

# index and evaluate share their model-spec options (cli/model_spec_options.h): --set
# key=value, checked by ModelSpec::validate; --help lists every key with its default in the
# shortest form that reads back (not 0.0050000000000000001).
motiondb_cli_test(evaluate_unknown_setting "--set colour=3: unknown setting 'colour=3'.*exit=2"
                  evaluate --db usage.db --set colour=3)
motiondb_cli_test(evaluate_bad_learning_rate
                  "--set bias_learning_rate=0: weight_learning_rate and bias_learning_rate must be.*exit=2"
                  evaluate --db usage.db --set bias_learning_rate=0)
motiondb_cli_test(index_bad_epochs "--set epochs=0: epochs must be at least 1.*exit=2"
                  index --db usage.db --set epochs=0)
motiondb_cli_test(index_bad_preset "unknown preset 'best'.*exit=2" index --db usage.db --preset best)
motiondb_cli_test(index_help
                  "--preset NAME \\(=full\\).*presets \\(--preset NAME\\):.*finger-motion .*weight_learning_rate=0\\.005[^0-9].*weight_cost=2e-05[^0-9].*exit=0"
                  index --help)
# Issue 26: index shows at most 15 options, evaluate and evaluate-fingers at most 25.
add_test(NAME cli_help_counts
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/help_counts.sh $<TARGET_FILE:motiondb_cli>)
