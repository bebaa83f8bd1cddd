# CLI tests of `motiondb evaluate` (uses motiondb_cli_test from import_cli.cmake).
motiondb_cli_test(evaluate_help "usage: motiondb evaluate --db FILE.*--match-hand.*exit=0"
                  evaluate --help)
motiondb_cli_test(evaluate_no_db "'--db' is required.*exit=2" evaluate --protocol loto)
motiondb_cli_test(evaluate_kfold_needs_folds "--protocol kfold needs --folds K.*exit=2"
                  evaluate --db usage.db --protocol kfold)
motiondb_cli_test(evaluate_folds_with_loo "--folds does not apply to --protocol loo.*exit=2"
                  evaluate --db usage.db --protocol loo --folds 5)
motiondb_cli_test(evaluate_bad_protocol "unknown protocol 'jackknife'.*exit=2"
                  evaluate --db usage.db --protocol jackknife)
motiondb_cli_test(evaluate_bad_configuration "unknown configuration 'best'.*exit=2"
                  evaluate --db usage.db --configurations full,best)
motiondb_cli_test(evaluate_grid_needs_rbm "must use the RBM.*exit=2"
                  evaluate --db usage.db --configurations euclidean --grid)
motiondb_cli_test(evaluate_bad_epochs "--epochs must be at least 1.*exit=2"
                  evaluate --db usage.db --epochs 0)
motiondb_cli_test(evaluate_missing_store "nothere.db.*exit=1" evaluate --db nothere.db)

motiondb_cli_realdata_test(evaluate_realdata bandai1_gestures
  "rm -f eval.db* eval.svg && \"$0\" import --db eval.db --label-pattern '^dataset-\\d+_(.+?)_[^_]+_\\d+\\.bvh$' \"$d\"/bandai1_gestures/*.bvh >/dev/null && \"$0\" evaluate --db eval.db --configurations euclidean,jorg2012 --format json --svg eval.svg && grep -c 'class=\"cell\"' eval.svg"
  "\\{\"protocol\":\"loto\",\"configurations\":\\[\\{\"name\":\"euclidean\".*\"name\":\"jorg2012\".*\"settings\":.*\"data\":.*\n36\nexit=0")

# Leave-one-style-out: --protocol groups needs a pattern with a capture group; every Bandai take
# name matches '_([a-z-]+)_[0-9]+$' (its style), one fold per style.
motiondb_cli_test(evaluate_groups_needs_pattern "--protocol groups needs --group-pattern RE.*exit=2"
                  evaluate --db usage.db --protocol groups)
motiondb_cli_test(evaluate_match_and_any_hand "--match-hand and --any-hand exclude each other.*exit=2"
                  evaluate --db usage.db --match-hand --any-hand)
motiondb_cli_test(evaluate_bad_k_grid "--k-grid values are whole numbers.*exit=2"
                  evaluate --db usage.db --k-grid 1.5)
motiondb_cli_realdata_test(evaluate_groups_realdata bandai1_gestures
  "rm -f groups.db* && \"$0\" import --db groups.db --label-pattern '^dataset-\\d+_(.+?)_[^_]+_\\d+\\.bvh$' \"$d\"/bandai1_gestures/*.bvh >/dev/null && \"$0\" evaluate --db groups.db --protocol groups --group-pattern '_([a-z-]+)_[0-9]+$' --configurations euclidean-extended,jorg2012 --format json --no-record"
  "\\{\"protocol\":\"groups\",\"configurations\":\\[\\{\"name\":\"euclidean-extended\".*\"folds\":10,.*\"group_pattern\":\"_\\(\\[a-z-\\]\\+\\)_\\[0-9\\]\\+\\$\".*\"name\":\"jorg2012\".*exit=0")

# index and evaluate share their model-spec options (indexer/model_spec_options.h): --lr1 and
# --lr2 are the older, unlisted spelling of --weight-lr and --bias-lr.
motiondb_cli_test(evaluate_lr1_alias "--weight-lr and --bias-lr must be positive.*exit=2"
                  evaluate --db usage.db --lr1 0)
motiondb_cli_test(evaluate_lr1_with_weight_lr "--lr1 is --weight-lr: give one of them.*exit=2"
                  evaluate --db usage.db --lr1 0.01 --weight-lr 0.01)
motiondb_cli_test(index_bad_epochs "--epochs must be at least 1.*exit=2"
                  index --db usage.db --epochs 0)
motiondb_cli_test(index_lr2_alias "--weight-lr and --bias-lr must be positive.*exit=2"
                  index --db usage.db --lr2 0)
