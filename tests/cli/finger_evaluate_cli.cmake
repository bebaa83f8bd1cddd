# CLI tests of `motiondb evaluate-fingers` (uses motiondb_cli_test from import_cli.cmake).
motiondb_cli_test(evaluate_fingers_help
                  "usage: motiondb evaluate-fingers --db FILE --take TAKE.bvh.*--loto.*--store-fraction F \\(=0\\.7\\).*--synthesis KEY=VALUE.*--allow-other-takes.*synthesis keys.*anchor_weight=0\\.6 .*exit=0"
                  evaluate-fingers --help)
motiondb_cli_test(evaluate_fingers_no_take "give one of --take, --query-takes and --loto.*exit=2"
                  evaluate-fingers --db fingers.db)
motiondb_cli_test(evaluate_fingers_take_and_query_takes
                  "give one of --take, --query-takes and --loto.*exit=2"
                  evaluate-fingers --db fingers.db --take a.bvh --query-takes b.bvh)
motiondb_cli_test(evaluate_fingers_loto_with_take "give one of --take, --query-takes and --loto.*exit=2"
                  evaluate-fingers --loto --db fingers.db --take a.bvh)
motiondb_cli_test(evaluate_fingers_loto_missing_store "nothere.db: no such store.*exit=1"
                  evaluate-fingers --loto --db nothere.db)
motiondb_cli_test(evaluate_fingers_bad_fraction "store_fraction must be inside \\(0, 1\\).*exit=2"
                  evaluate-fingers --db fingers.db --take a.bvh --store-fraction 1.5)
motiondb_cli_test(evaluate_fingers_bad_consensus_weight
                  "--synthesis consensus_weight=-1: consensus_weight must be finite and >= 0, got -1.*exit=2"
                  evaluate-fingers --db fingers.db --take a.bvh --synthesis consensus_weight=-1)
motiondb_cli_test(evaluate_fingers_unknown_synthesis_setting
                  "--synthesis blend=1: unknown setting 'blend=1'.*exit=2"
                  evaluate-fingers --db fingers.db --take a.bvh --synthesis blend=1)
motiondb_cli_test(evaluate_fingers_bad_spec_setting "--set hidden=0: hidden must be in \\[1, .*exit=2"
                  evaluate-fingers --db fingers.db --take a.bvh --set hidden=0)
motiondb_cli_test(evaluate_fingers_bad_method "unknown method 'best'.*exit=2"
                  evaluate-fingers --db fingers.db --take a.bvh --methods mean-pose,best)
motiondb_cli_test(evaluate_fingers_missing_take "nothere.bvh: cannot open the take.*exit=1"
                  evaluate-fingers --db fingers.db --take nothere.bvh)

# Issue 16: a store that already holds the evaluated take is refused (exit 1) before anything is
# written, with or without --allow-other-takes (the same bytes are never other data).
add_test(NAME cli_evaluate_fingers_contaminated
         COMMAND sh -c "exec 2>&1; cd '${motiondb_cli_dir}' && rm -rf contaminated contaminated.db* && \"$0\" generate --out contaminated --variations 1 >/dev/null && t=contaminated/ok_v1.bvh && \"$0\" import --db contaminated.db \"$t\" >/dev/null && \"$0\" evaluate-fingers --db contaminated.db --take \"$t\" --methods mean-pose; echo \"exit=$?\"; \"$0\" evaluate-fingers --db contaminated.db --take \"$t\" --methods mean-pose --allow-other-takes; echo \"exit=$?\"; \"$0\" info --db contaminated.db"
                 $<TARGET_FILE:motiondb_cli>)
set_tests_properties(cli_evaluate_fingers_contaminated PROPERTIES PASS_REGULAR_EXPRESSION
  "take 1 'ok_v1' has the bytes of [^\n]*contaminated/ok_v1.bvh: the store already holds the held-out frames[^\n]*\nexit=1\n[^\n]*already holds the held-out frames[^\n]*\nexit=1\n.*takes: 1")

motiondb_cli_realdata_test(evaluate_fingers_realdata genea2023_twh/sample1.bvh
  "rm -f genea_fingers.db* && \"$0\" evaluate-fingers --db genea_fingers.db --take \"$d\"/genea2023_twh/sample1.bvh --methods mean-pose,random-segment --format json && \"$0\" evaluate-fingers --db genea_fingers.db --take \"$d\"/genea2023_twh/sample1.bvh --methods mean-pose"
  "\\{\"protocol\": \"fingers\", \"take\": \"sample1\".*\"split_frame\": 531.*\"method\": \"mean-pose\".*\"liveliness\": \\{\"ratio\": 0\\.0,.*\"method\": \"random-segment\".*store frames \\[0, 531\\), held out \\[531, 759\\).*mean-pose +baseline.*exit=0")

# Issue 13: the sweep rows and the trade-off SVG (42 settings, one dot each; the mean pose and the
# captured motion as squares).
motiondb_cli_realdata_test(evaluate_fingers_sweep_realdata genea2023_twh/sample1.bvh
  "rm -f genea_sweep.db* genea_tradeoff.svg && \"$0\" evaluate-fingers --db genea_sweep.db --take \"$d\"/genea2023_twh/sample1.bvh --methods default,mean-pose --no-record --sweep --tradeoff-svg genea_tradeoff.svg && echo settings=$(grep -c '<circle class=\"setting\"' genea_tradeoff.svg) && grep -c 'class=\"reference' genea_tradeoff.svg"
  "synthesis sweep.*anchor 0.6, match speed 1.0 .*anchor 1.0, match speed 1.2.*settings=42\n2\n.*exit=0")

# Issue 13 item 5: whole takes. Leave one take out over two generated finger takes (the store keeps
# its two takes and gains one evaluation row per take and method), then one take queried whole
# against a store of the other; a query take the store holds is refused.
add_test(NAME cli_evaluate_fingers_whole_takes
         COMMAND sh -c "exec 2>&1; cd '${motiondb_cli_dir}' && rm -rf whole whole*.db* && \"$0\" generate --out whole --variations 2 >/dev/null && \"$0\" import --db whole.db whole/ok_v1.bvh whole/ok_v2.bvh >/dev/null && \"$0\" evaluate-fingers --loto --db whole.db --methods mean-pose,random-segment --format json; echo \"exit=$?\"; \"$0\" info --db whole.db | grep takes; sqlite3 whole.db 'SELECT count(*) FROM evaluation'; \"$0\" import --db whole1.db whole/ok_v1.bvh >/dev/null && \"$0\" evaluate-fingers --db whole1.db --query-takes whole/ok_v2.bvh --methods mean-pose --no-record; echo \"exit=$?\"; \"$0\" evaluate-fingers --db whole1.db --query-takes whole/ok_v1.bvh --methods mean-pose; echo \"exit=$?\""
                 $<TARGET_FILE:motiondb_cli>)
set_tests_properties(cli_evaluate_fingers_whole_takes PROPERTIES PASS_REGULAR_EXPRESSION
  "\\{\"protocol\": \"fingers-loto\", \"takes\": \\[\\{\"protocol\": \"fingers\", \"take\": \"ok_v1\".*\"take\": \"ok_v2\".*\"total\": \\[\\{\"method\": \"mean-pose\".*\"method\": \"random-segment\".*exit=0\ntakes: 2 .*\n4\n.*fingers-query-takes, take 1 of 1\nfinger accuracy: ok_v2, queried whole: [0-9]+ frames.*total over 1 takes.*exit=0\n.*has the bytes of[^\n]*ok_v1.bvh.*exit=1")
