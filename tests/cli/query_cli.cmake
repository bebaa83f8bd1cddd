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

# Issue 24: messages a user can act on, given before any work.
motiondb_cli_test(query_no_body "no body motion to query: name BODY.*exit=2" query --db x.db)
motiondb_cli_test(query_synthesize_and_out_dir
                  "--synthesize \\(one input\\) and --out-dir \\(a batch\\) exclude each other.*exit=2"
                  query --db x.db --synthesize o.bvh --out-dir out a.bvh)
add_test(NAME cli_query_out_dir_is_a_file
         COMMAND sh -c "exec 2>&1; cd '${motiondb_cli_dir}' && echo x > not_a_folder && \"$0\" query --db x.db --out-dir not_a_folder a.bvh b.bvh; echo \"exit=$?\""
                 $<TARGET_FILE:motiondb_cli>)
set_tests_properties(cli_query_out_dir_is_a_file PROPERTIES PASS_REGULAR_EXPRESSION
  "^motiondb: not_a_folder: --out-dir is not a folder\nexit=1\n$")
motiondb_cli_test(query_jsonl_refused_before_the_batch
  "^\\{\"input\": \"a.bvh\", \"error\": \"nothere.db: [^\n]*\\}\n\\{\"input\": \"b.bvh\", \"error\": \"nothere.db: [^\n]*\\}\nmotiondb: nothere.db: [^\n]*\nquery: 0 of 2 inputs answered, 2 failed \\(nothing ran\\)\nexit=1\n$"
  query --db nothere.db --format jsonl a.bvh b.bvh)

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
motiondb_query_test(links
  "\\{\"input\": \"links/loop.bvh\", \"error\": \"links/loop.bvh: [^\n]*\\}\n.*query: 2 of 3 inputs answered, 1 failed[^\n]*\nexit=1\n$")
motiondb_query_test(existing
  "^exit=1\nmotiondb: out/[a-z_-]+v1.bvh: already exists; --force replaces it\nquery: 1 of 2 inputs answered, 1 failed[^\n]*\nkept: mine\nexit=0\nHIERARCHY\n$")
motiondb_query_test(folder
  "^exit=0\nquery: 8 of 8 inputs answered, 0 failed[^\n]*\ninputs: 8 outputs: 8\nmotiondb: g/[a-z_-]+v1.bvh: the output of g/[a-z_-]+v1.bvh would overwrite an input\nexit=1\n$")
motiondb_query_test(killed
  "killed: 137\n(Killed\n)?after the kill: [0-9]+ of 40 outputs, all whole\nrerun without --force: exit=1 [0-9]+ refused\nexit=0\ncomplete: 40 of 40 equal to the clean run, 0 other files but temporaries\n$")
