# CLI tests of `motiondb evaluate --protocol fingers` (uses motiondb_cli_test from import_cli.cmake).
motiondb_cli_test(evaluate_fingers_help
                  "usage: motiondb evaluate --protocol fingers --db FILE --take TAKE.bvh.*--store-fraction.*exit=0"
                  evaluate --protocol fingers --help)
motiondb_cli_test(evaluate_fingers_no_take "'--take' is required.*exit=2"
                  evaluate --protocol fingers --db fingers.db)
motiondb_cli_test(evaluate_fingers_bad_fraction "--store-fraction must be inside \\(0, 1\\).*exit=2"
                  evaluate --protocol=fingers --db fingers.db --take a.bvh --store-fraction 1.5)
motiondb_cli_test(evaluate_fingers_bad_method "unknown method 'best'.*exit=2"
                  evaluate --protocol fingers --db fingers.db --take a.bvh --methods mean-pose,best)
motiondb_cli_test(evaluate_fingers_missing_take "nothere.bvh: cannot open the take.*exit=1"
                  evaluate --protocol fingers --db fingers.db --take nothere.bvh)

motiondb_cli_realdata_test(evaluate_fingers_realdata genea2023_twh/sample1.bvh
  "rm -f genea_fingers.db* && \"$0\" evaluate --protocol fingers --db genea_fingers.db --take \"$d\"/genea2023_twh/sample1.bvh --methods mean-pose,random-segment --format json && \"$0\" evaluate --protocol fingers --db genea_fingers.db --take \"$d\"/genea2023_twh/sample1.bvh --methods mean-pose"
  "\\{\"protocol\": \"fingers\", \"take\": \"sample1\".*\"split_frame\": 531.*\"method\": \"mean-pose\".*\"liveliness\": \\{\"ratio\": 0,.*\"method\": \"random-segment\".*store frames \\[0, 531\\), held out \\[531, 759\\).*mean-pose +baseline.*exit=0")
