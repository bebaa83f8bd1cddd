# CLI tests of `motiondb verify` (uses motiondb_cli_test from import_cli.cmake): usage errors, and a
# small generated store with indices checked as built, with a corrupted index, one that misses a
# take imported after indexing (a warning), a missing one, indices moved to a folder given with --index, a newer
# model trained with --train-only, and a store indexed twice.
motiondb_cli_test(verify_help "usage: motiondb verify --db FILE.*--index.*exit=0" verify --help)
motiondb_cli_test(verify_no_db "'--db' is required.*exit=2" verify)
motiondb_cli_test(verify_missing_store "nothere.db: no such store.*exit=1" verify --db nothere.db)

function(motiondb_verify_test scenario expected)
  add_test(NAME cli_verify_${scenario}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/verify_cli.sh $<TARGET_FILE:motiondb_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_verify/${scenario} ${scenario})
  set_tests_properties(cli_verify_${scenario} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}")
endfunction()
motiondb_verify_test(good
  "ok   store: integrity_check: ok\n.*ok   segments: tile each take per hand.*ok   index P5 \\(model 1\\): header, payload, identity.*verified: 16 checks, 0 failed\nexit=0")
motiondb_verify_test(corrupt-index
  "FAIL index P2 \\(model 1\\): header, payload, identity: [^\n]*model_1_phase_P2.mdbidx: header CRC-32C mismatch.*NOT verified: 16 checks, 1 failed\nexit=1")
# Issue 24: a take imported after indexing is a warning (queries answer without it), not a failure.
motiondb_verify_test(stale-index
  "ok   phase_index: rows fit models and segments: 5 rows\n.*warn phase_index: every take in the index: 1 take of the store not in the index [^\n]*take 9 \\(ok_v1\\)[^\n]*\n.*ok   index P1 \\(model 1\\): header, payload, identity.*verified: 16 checks, 0 failed, 1 warning\nexit=0")
motiondb_verify_test(missing-index
  "FAIL index P4 \\(model 1\\): files: [^\n]*model_1_phase_P4.mdbidx: missing; run `motiondb index --db v.db`.*exit=1")
motiondb_verify_test(moved-index "verified: 16 checks, 0 failed\nexit=0")
# Issue 14: a newest model trained with --train-only is not a failure while model 1 answers.
motiondb_verify_test(train-only
  "ok   queries: a model with indices answers: model 1, the newest with indices; model 2 \\(the newest\\) has none \\(trained with --train-only.*verified: 16 checks, 0 failed\nexit=0")
# Indexed twice: only model 2's files and rows remain, and they verify (before per-model file
# names, the first model's rows stayed and failed against the second's files).
motiondb_verify_test(reindexed
  "^model_2_phase_P1.mdbidx\nmodel_2_phase_P2.mdbidx\nmodel_2_phase_P3.mdbidx\nmodel_2_phase_P4.mdbidx\nmodel_2_phase_P5.mdbidx\n.*ok   index P5 \\(model 2\\): header, payload, identity.*verified: 16 checks, 0 failed\nexit=0")
