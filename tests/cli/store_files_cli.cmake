# CLI tests of a store's files (issue 24), scenarios of tests/cli/store_files_cli.sh on a small
# generated store: copied, moved and renamed stores and index folders, `query --index`, a store read
# by another user from a folder it cannot write, imports and re-segmentation after indexing, the
# leftovers of killed runs, and a first import that fails.
function(motiondb_store_files_test scenario expected)
  add_test(NAME cli_store_${scenario}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/store_files_cli.sh $<TARGET_FILE:motiondb_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_store/${scenario} ${scenario})
  set_tests_properties(cli_store_${scenario} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}"
                       ${ARGN})
endfunction()
motiondb_store_files_test(copy
  "^gesture vote: ok\nexit=0\nverified: [0-9]+ checks, 0 failed\n$")
motiondb_store_files_test(copy-emptied
  "^motiondb: c/q.db.indices/model_1_phase_P[1-5].mdbidx: index header does not exist; run `motiondb index --db c/q.db`[^\n]*--index DIR[^\n]*\nexit=1\nNOT verified: [0-9]+ checks, [1-9][0-9]* failed\noriginal untouched\n$")
motiondb_store_files_test(copy-no-folder
  "^motiondb: c/q.db.indices/model_1_phase_P[1-5].mdbidx: index header does not exist; run `motiondb index --db c/q.db`[^\n]*--index DIR[^\n]*\nexit=1\n$")
motiondb_store_files_test(copy-renamed
  "^motiondb: s/r.db.indices/model_1_phase_P[1-5].mdbidx: index header does not exist; run `motiondb index --db s/r.db`[^\n]*\nexit=1\noriginal untouched\n$")
motiondb_store_files_test(move
  "^gesture vote: ok\nexit=0\nverified: [0-9]+ checks, 0 failed\n$")
motiondb_store_files_test(index-option
  "^gesture vote: ok\nexit=0\nmotiondb: s/q.db.indices/model_1_phase_P[1-5].mdbidx: index header does not exist[^\n]*\nexit=1\n$")
motiondb_store_files_test(readonly
  "^gesture vote: ok\nexit=0\ntakes: 8[^\n]*\nexit=0\nverified: [0-9]+ checks, 0 failed\nexit=0\nwal and shm files: 0\n$|^skipped: "
  SKIP_REGULAR_EXPRESSION "^skipped: ")
# Issue 24, item 3: an import after indexing leaves the index answering, with a note in the
# table, the JSON and the batch's summary, and a warning (not a failure) from verify; changed
# segments (re-segmentation, --replace) still make it stale.
motiondb_store_files_test(new-take
  "^note: 1 take of the store is not in the index \\(imported after it was built\\); run `motiondb index --db s/q.db` to add it\nexit=0\njson note: \"1 take of the store is not in the index[^\n]*\nmotiondb: note: 1 take of the store is not in the index[^\n]*\nquery: 1 of 1 inputs answered, 0 failed[^\n]*\nexit=0\nwarn phase_index: every take in the index: 1 take of the store not in the index[^\n]*take 9 \\(ok_v1\\)[^\n]*\nverified: [0-9]+ checks, 0 failed, 1 warning\n$")
motiondb_store_files_test(resegmented
  "^motiondb: s/q.db.indices/model_1_phase_P1.mdbidx: built with segments_sha256 [0-9a-f]+, the store has [0-9a-f]+; run `motiondb index --db s/q.db`\nexit=1\nexit=1\nFAIL index P1 \\(model 1\\): header, payload, identity: [^\n]*built with segments_sha256[^\n]*\n$")
motiondb_store_files_test(replaced
  "^motiondb: s/q.db.indices/model_1_phase_P1.mdbidx: built with segments_sha256 [0-9a-f]+, the store has [0-9a-f]+; run `motiondb index --db s/q.db`\nexit=1\n$")
# Item 8: what killed runs leave is reported and removed; a failed first import creates nothing.
motiondb_store_files_test(index-leftovers
  "^exit=0\nwarn index folder: no leftovers of killed runs: 2 files of interrupted runs, never loaded: s/q.db.indices/model_7_phase_P1.mdbidx.tmp, s/q.db.indices/model_7_phase_P2-0123456789abcdef.flann.tmp; the next `motiondb index --db s/q.db` removes them\ntemporaries after index: 0\n$")
motiondb_store_files_test(batch-leftovers
  "^query: 1 of 1 inputs answered, 0 failed[^\n]*\nexit=0\nnotes.bvh.[0-9]+-0.tmp\nok_v1.bvh\nok_v1.bvh.[0-9]+-0.tmp\n$")
motiondb_store_files_test(first-import
  "^exit=1\nfiles: 0\nexit=1\ntakes: 1 [^\n]*\n$")
