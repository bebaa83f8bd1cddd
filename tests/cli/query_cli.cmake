# CLI tests of `motiondb query` with several inputs (uses motiondb_cli_test from import_cli.cmake):
# usage errors, then scenarios of tests/cli/query_cli.sh on a small generated store: mixed good and
# bad inputs, an existing output, a folder with threads, and a kill in the middle.
motiondb_cli_test(query_help "usage: motiondb query --db FILE \\[options\\] BODY.*--out-dir.*--threads.*exit=0"
                  query --help)
motiondb_cli_test(query_bad_format "--format must be table, json, tsv or jsonl.*exit=2"
                  query --db x.db --format xml a.bvh)
motiondb_cli_test(query_synthesize_many "--synthesize takes one input; use --out-dir.*exit=2"
                  query --db x.db --synthesize o.bvh a.bvh b.bvh)
motiondb_cli_test(query_json_many "several inputs print --format table or jsonl.*exit=2"
                  query --db x.db --format json a.bvh b.bvh)
motiondb_cli_test(query_threads_zero "--threads must be at least 1.*exit=2"
                  query --db x.db --threads 0 a.bvh)

function(motiondb_query_test scenario expected)
  add_test(NAME cli_query_${scenario}
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/query_cli.sh $<TARGET_FILE:motiondb_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli_query/${scenario} ${scenario})
  set_tests_properties(cli_query_${scenario} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}")
endfunction()
motiondb_query_test(mixed
  "^\\{\"input\": \"g/[a-z_-]+v1.bvh\", \"output\": \"out/[a-z_-]+v1.bvh\", \"frame_time\": [^\n]*\"gesture_vote\": [^\n]*\\}\n\\{\"input\": \"broken.bvh\", \"error\": \"broken.bvh:[0-9]+: [^\n]*\nmotiondb: broken.bvh:[0-9]+: [^\n]*\n\\{\"input\": \"missing.bvh\", \"error\": [^\n]*\nmotiondb: missing.bvh[^\n]*\n\\{\"input\": \"g/[^\n]*\"output\": \"out/[^\n]*\\}\nquery: 2 of 4 inputs answered, 2 failed \\([0-9]+ segments, [0-9.]+ s\\)\nexit=1\n[a-z_-]+v1.bvh\n[a-z_-]+v1.bvh\n$")
motiondb_query_test(physical
  "^\\{\"input\": \"g/[a-z_-]+v1.bvh\", \"output\": \"out/[^\n]*\\}\n\\{\"input\": \"tiny.bvh\", \"error\": \"tiny.bvh:[0-9]+: frame time 1e-12 s is outside the physical range \\[1e-05, 10\\] s[^\n]*\nmotiondb: tiny.bvh:[0-9]+: [^\n]*\n\\{\"input\": \"empty.bvh\", \"error\": \"empty.bvh: has no frames: nothing to query\"\\}\nmotiondb: empty.bvh: has no frames: nothing to query\n\\{\"input\": \"g/[^\n]*\"output\": \"out/[^\n]*\\}\nquery: 2 of 4 inputs answered, 2 failed \\([0-9]+ segments, [0-9.]+ s\\)\nexit=1\n[a-z_-]+v1.bvh\n[a-z_-]+v1.bvh\n$")
motiondb_query_test(existing
  "^exit=1\nmotiondb: out/[a-z_-]+v1.bvh: already exists; --force replaces it\nquery: 1 of 2 inputs answered, 1 failed[^\n]*\nkept: mine\nexit=0\nHIERARCHY\n$")
motiondb_query_test(folder
  "^exit=0\nquery: 8 of 8 inputs answered, 0 failed[^\n]*\ninputs: 8 outputs: 8\nmotiondb: g/[a-z_-]+v1.bvh: the output of g/[a-z_-]+v1.bvh would overwrite an input\nexit=1\n$")
motiondb_query_test(killed
  "killed: 137\n(Killed\n)?after the kill: [0-9]+ of 40 outputs, all whole\nrerun without --force: exit=1 [0-9]+ refused\nexit=0\ncomplete: 40 of 40 equal to the clean run, 0 other files but temporaries\n$")
