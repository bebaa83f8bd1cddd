# CLI tests of `motiondb import` and `motiondb info`: each runs the binary through sh, appends
# "exit=<code>" to the output and matches the whole output against a regular expression.
set(motiondb_cli_dir ${CMAKE_CURRENT_BINARY_DIR}/cli_import)
file(MAKE_DIRECTORY ${motiondb_cli_dir})

function(motiondb_cli_test name expected)
  add_test(NAME cli_${name}
           COMMAND sh -c "cd '${motiondb_cli_dir}' && \"$0\" \"$@\" 2>&1; echo \"exit=$?\""
                   $<TARGET_FILE:motiondb_cli> ${ARGN})
  set_tests_properties(cli_${name} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}")
endfunction()

# A CLI test on the real captures, registered whether or not they are there. When the test runs,
# `needed` (a path below the data folder) is checked; where it is missing the test prints "real
# captures not found: <path>" and CTest reports it skipped (SKIP_REGULAR_EXPRESSION: the skip
# comes from this check only). MOTIONDB_TEST_DATA_DIR in the environment replaces the configured
# folder. In `script`, "$0" is the motiondb binary and "$d" the data folder; it runs in
# ${motiondb_cli_dir}, and "exit=<code>" of its last command is appended.
function(motiondb_cli_realdata_test name needed script expected)
  add_test(NAME cli_${name}
           COMMAND sh -c "exec 2>&1; d=\${MOTIONDB_TEST_DATA_DIR:-'${MOTIONDB_TEST_DATA_DIR}'}; if [ ! -e \"$d/${needed}\" ]; then echo \"real captures not found: $d/${needed}\"; exit 0; fi; cd '${motiondb_cli_dir}' && ${script}; echo \"exit=$?\""
                   $<TARGET_FILE:motiondb_cli>)
  set_tests_properties(cli_${name} PROPERTIES PASS_REGULAR_EXPRESSION "${expected}"
                       SKIP_REGULAR_EXPRESSION "${motiondb_realdata_skip}")
endfunction()

motiondb_cli_test(import_help "usage: motiondb import --db FILE.*exit=0" import --help)
motiondb_cli_test(import_no_files "no files to import.*exit=2" import --db usage.db)
motiondb_cli_test(import_no_db "'--db' is required.*exit=2" import a.bvh)
motiondb_cli_test(import_two_label_sources "exclude each other.*exit=2"
                  import --db usage.db --labels l.csv --label-pattern "(x)" a.bvh)
motiondb_cli_test(import_bad_label_pattern "exactly one capture group.*exit=2"
                  import --db usage.db --label-pattern "(a)_(b)" a.bvh)
motiondb_cli_test(import_bad_label_csv
                  "one_field.csv:2: expected 2 fields \\(file,gesture\\), found 1.*exit=1"
                  import --db usage.db --labels ${CMAKE_CURRENT_SOURCE_DIR}/bad_input/csv/one_field.csv
                  a.bvh)
motiondb_cli_test(import_missing_file "missing.bvh: no such.*failed 1.*exit=1"
                  import --db missing.db missing.bvh)
motiondb_cli_test(import_asf_file "an ASF file is a skeleton, not a take.*exit=1"
                  import --db asf.db ${CMAKE_CURRENT_SOURCE_DIR}/bad_input/amc/base.asf)
motiondb_cli_test(info_missing_store "nothere.db: no such store.*exit=1"
                  info --db nothere.db)
motiondb_cli_test(info_help "usage: motiondb info --db FILE.*exit=0" info --help)

motiondb_cli_realdata_test(import_info_realdata bandai1_gestures
  "rm -f real.db* && \"$0\" import --db real.db --label-pattern '^dataset-\\d+_(.+?)_[^_]+_\\d+\\.bvh$' \"$d\"/bandai1_gestures/*.bvh && \"$0\" import --db real.db \"$d\"/bandai1_gestures/*.bvh && \"$0\" info --db real.db"
  "imported [1-9][0-9]* takes, replaced 0 .*failed 0.*already imported as take 1 .*imported 0 takes.*skipped [1-9][0-9]*, failed 0.*gestures: [1-9][0-9]* labels.*bow: [1-9][0-9]* takes.*unlabelled takes: 0.*exit=0")

# `motiondb plot segments`: the bands of every take and hand of a generated store against the
# stored segments (read back with the sqlite3 shell), and the error cases.
add_test(NAME cli_plot_segments
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/plot_check.sh $<TARGET_FILE:motiondb_cli>
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_plot)
set_tests_properties(cli_plot_segments PROPERTIES PASS_REGULAR_EXPRESSION
  "bands checked: [1-9][0-9]*\n.*no such take.*--hand must be left or right.*plot check ok")

# `motiondb plot fingers` and `motiondb plot hands` on a generated take, and their errors.
add_test(NAME cli_plot_fingers_hands
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/plot_fingers_hands.sh $<TARGET_FILE:motiondb_cli>
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_plot_fh
                 ${CMAKE_CURRENT_SOURCE_DIR}/bad_input/bvh/bad_number.bvh)
set_tests_properties(cli_plot_fingers_hands PROPERTIES PASS_REGULAR_EXPRESSION
  "default panels: 4, captured curves: 4\nchosen panels: 2\nwrote h.svg: 3 frames of 2 take\\(s\\)\nhands: 24, fingers: 120\ndefault-frame hands: 12\n.*nothere.bvh: no such.*exit=1.*short.bvh: has [0-9]+ frames.*exit=1.*no joint named 'RightHandIndex9'.*exit=1.*bad_number.bvh:[0-9]+: .*exit=1.*frame 99999 is outside.*exit=1.*--frames: not a number: 'x'.*exit=2.*missing.bvh: no such.*exit=1.*can plot segments, fingers or hands, not 'bogus'.*exit=2.*plot fingers/hands check ok")
motiondb_cli_realdata_test(plot_fingers_hands_realdata cmu_subject02/02_01.amc
  "\"$0\" plot hands \"$d\"/cmu_subject02/02_01.amc --skeleton \"$d\"/cmu_subject02/02.asf --frames 0,100 --compare \"$d\"/genea2023_twh/sample1.bvh -o rd_hands.svg && grep -c 'class=\"finger\"' rd_hands.svg && \"$0\" plot fingers --captured \"$d\"/genea2023_twh/sample1.bvh --synthesized \"$d\"/genea2023_twh/sample1.bvh --joint b_r_thumb2 --joint b_l_pinky3 -o rd_fingers.svg && grep -c 'class=\"panel\"' rd_fingers.svg"
  "wrote rd_hands.svg: 2 frames of 2 take\\(s\\)\n56\nwrote rd_fingers.svg\n2\nexit=0")

# Issue 24: a frame time outside 1e-5..10 s (1e-12 crashed the import), a take without frames and
# an absurd --amc-fps are refused, naming the file and line.
add_test(NAME cli_import_unphysical
         COMMAND sh -c "exec 2>&1; cd '${motiondb_cli_dir}' && rm -rf unphysical unphysical.db* && \"$0\" generate --out unphysical --variations 1 >/dev/null && sed 's/^Frame Time:.*/Frame Time: 1e-12/' unphysical/ok_v1.bvh > unphysical/tiny.bvh && awk '/^Frames:/ { print \"Frames: 0\"; next } { print } /^Frame Time:/ { exit }' unphysical/ok_v1.bvh > unphysical/empty.bvh && \"$0\" import --db unphysical.db unphysical/tiny.bvh unphysical/empty.bvh; echo \"exit=$?\""
                 $<TARGET_FILE:motiondb_cli>)
set_tests_properties(cli_import_unphysical PROPERTIES PASS_REGULAR_EXPRESSION
  "unphysical/tiny.bvh:[0-9]+: frame time 1e-12 s is outside the physical range \\[1e-05, 10\\] s[^\n]*\n[^\n]*unphysical/empty.bvh: the take has no frames: not imported\n.*failed 2\nexit=1\n")
motiondb_cli_test(import_amc_fps_absurd
                  "--amc-fps must lie in \\[0.1, 1e\\+05\\] frames per second, not 1e\\+12.*exit=2"
                  import --db usage.db --amc-fps 1e12 a.amc)

# Issue 24: a folder stands for its takes (it said "unsupported file type ''"); a file name with a
# newline keeps its message on one line.
add_test(NAME cli_import_folder
         COMMAND sh -c "exec 2>&1; cd '${motiondb_cli_dir}' && rm -rf folder_in folder.db* && \"$0\" generate --out folder_in --variations 1 >/dev/null && \"$0\" import --db folder.db folder_in; echo \"exit=$?\"; \"$0\" import --db folder.db \"$(printf 'two\\nlines.bvh')\"; echo \"exit=$?\""
                 $<TARGET_FILE:motiondb_cli>)
set_tests_properties(cli_import_folder PROPERTIES PASS_REGULAR_EXPRESSION
  "imported 8 takes, replaced 0 [^\n]*failed 0\nexit=0\nmotiondb: two\\\\nlines.bvh: [^\n]*\nimported 0 takes[^\n]*failed 1\nexit=1\n$")
