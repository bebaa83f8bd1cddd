# CLI tests of `motiondb evaluate --protocol fingers` (uses motiondb_cli_test from import_cli.cmake).
motiondb_cli_test(evaluate_fingers_help
                  "usage: motiondb evaluate --protocol fingers --db FILE --take TAKE.bvh.*--store-fraction.*--allow-other-takes.*exit=0"
                  evaluate --protocol fingers --help)
motiondb_cli_test(evaluate_fingers_no_take "'--take' is required.*exit=2"
                  evaluate --protocol fingers --db fingers.db)
motiondb_cli_test(evaluate_fingers_bad_fraction "--store-fraction must be inside \\(0, 1\\).*exit=2"
                  evaluate --protocol=fingers --db fingers.db --take a.bvh --store-fraction 1.5)
motiondb_cli_test(evaluate_fingers_bad_method "unknown method 'best'.*exit=2"
                  evaluate --protocol fingers --db fingers.db --take a.bvh --methods mean-pose,best)
motiondb_cli_test(evaluate_fingers_missing_take "nothere.bvh: cannot open the take.*exit=1"
                  evaluate --protocol fingers --db fingers.db --take nothere.bvh)

# Issue 16: a store that already holds the evaluated take is refused (exit 1) before anything is
# written, with or without --allow-other-takes (the same bytes are never other data).
add_test(NAME cli_evaluate_fingers_contaminated
         COMMAND sh -c "exec 2>&1; cd '${motiondb_cli_dir}' && rm -rf contaminated contaminated.db* && \"$0\" generate --out contaminated --variations 1 >/dev/null && t=contaminated/ok_v1.bvh && \"$0\" import --db contaminated.db \"$t\" >/dev/null && \"$0\" evaluate --protocol fingers --db contaminated.db --take \"$t\" --methods mean-pose; echo \"exit=$?\"; \"$0\" evaluate --protocol fingers --db contaminated.db --take \"$t\" --methods mean-pose --allow-other-takes; echo \"exit=$?\"; \"$0\" info --db contaminated.db"
                 $<TARGET_FILE:motiondb_cli>)
set_tests_properties(cli_evaluate_fingers_contaminated PROPERTIES PASS_REGULAR_EXPRESSION
  "take 1 'ok_v1' has the bytes of [^\n]*contaminated/ok_v1.bvh: the store already holds the held-out frames[^\n]*\nexit=1\n[^\n]*already holds the held-out frames[^\n]*\nexit=1\n.*takes: 1")

motiondb_cli_realdata_test(evaluate_fingers_realdata genea2023_twh/sample1.bvh
  "rm -f genea_fingers.db* && \"$0\" evaluate --protocol fingers --db genea_fingers.db --take \"$d\"/genea2023_twh/sample1.bvh --methods mean-pose,random-segment --format json && \"$0\" evaluate --protocol fingers --db genea_fingers.db --take \"$d\"/genea2023_twh/sample1.bvh --methods mean-pose"
  "\\{\"protocol\": \"fingers\", \"take\": \"sample1\".*\"split_frame\": 531.*\"method\": \"mean-pose\".*\"liveliness\": \\{\"ratio\": 0\\.0,.*\"method\": \"random-segment\".*store frames \\[0, 531\\), held out \\[531, 759\\).*mean-pose +baseline.*exit=0")

# Issue 13: the sweep rows and the trade-off SVG (42 settings, one dot each; the mean pose and the
# captured motion as squares).
motiondb_cli_realdata_test(evaluate_fingers_sweep_realdata genea2023_twh/sample1.bvh
  "rm -f genea_sweep.db* genea_tradeoff.svg && \"$0\" evaluate --protocol fingers --db genea_sweep.db --take \"$d\"/genea2023_twh/sample1.bvh --methods default,mean-pose --no-record --sweep --tradeoff-svg genea_tradeoff.svg && echo settings=$(grep -c '<circle class=\"setting\"' genea_tradeoff.svg) && grep -c 'class=\"reference' genea_tradeoff.svg"
  "synthesis sweep.*anchor 0.6, match speed 1.0 .*anchor 1.0, match speed 1.2.*settings=42\n2\n.*exit=0")
