find_package(Catch2 2 REQUIRED)
include(Catch)

add_executable(motiondb_tests
  error_test.cc
  file_io_test.cc
  motion_test.cc
  bvh_test.cc
  asf_amc_test.cc
  kinematics_test.cc
  segmentation_test.cc
  gesture_instance_test.cc
  gesture_alignment_test.cc
  evaluation_shots_test.cc
  features_test.cc
  feature_families_test.cc
  analysis_test.cc
  json_test.cc
  query_json_test.cc
  plot_test.cc
  plot_fingers_test.cc
  plot_hands_test.cc
  indexing_test.cc
  query_test.cc
  finger_motion_test.cc
  finger_filler_test.cc
  finger_plan_test.cc
  instance_matching_test.cc
  hand_rig_test.cc
  generator_test.cc
  store_test.cc
  store_features_test.cc
  store_inspection_test.cc
  sha256_test.cc
  byte_codec_test.cc
  phase_index_test.cc
  phase_index_load_test.cc
  import_test.cc
  rbm_test.cc
  metric_test.cc
  model_selection_test.cc
  model_test.cc
  model_spec_test.cc
  evaluation_test.cc
  evaluation_groups_test.cc
  synthesis_test.cc
  synthesis_options_test.cc
  finger_retarget_test.cc
  rest_correction_test.cc
  finger_evaluation_test.cc
  within_set_regression_test.cc
  finger_takes_test.cc
  verify_test.cc
  store_files_test.cc
  reliability_test.cc
  test_util.cc
  test_util_catch.cc
  finger_test_util.cc
)
target_compile_definitions(motiondb_tests PRIVATE
  MOTIONDB_TEST_DATA_DIR="${MOTIONDB_TEST_DATA_DIR}"
  MOTIONDB_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  MOTIONDB_CLI_PATH="$<TARGET_FILE:motiondb_cli>")  # reliability_test runs the CLI
add_dependencies(motiondb_tests motiondb_cli)
target_link_libraries(motiondb_tests PRIVATE motiondb motiondb_eval motiondb_warnings Catch2::Catch2WithMain
                      nlohmann_json::nlohmann_json SQLite::SQLite3)  # store_test crafts damaged stores with raw SQL

# Unit tests: one CTest entry per TEST_CASE, real-data ones excluded. "-w NoTests": an entry whose
# filter selects no TEST_CASE fails (Catch exits 2) instead of passing with "No tests ran"; the
# ctest_entries test below checks that every TEST_CASE is run (issue 16).
catch_discover_tests(motiondb_tests TEST_SPEC "~[realdata]~[.]" TEST_PREFIX "unit: "
                     EXTRA_ARGS -w NoTests)

# Real-data tests: one entry. Where the data folder is absent, run_realdata.sh prints "real
# captures not found: <dir>" and CTest reports the entry skipped; the skip comes from that check
# only, never from Catch's exit status (the number of failed assertions). MOTIONDB_TEST_DATA_DIR in
# the environment replaces the configured folder at run time, for the Catch tests as well.
set(motiondb_realdata_skip "^real captures not found: ")
add_test(NAME realdata
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_realdata.sh ${MOTIONDB_TEST_DATA_DIR}
                 $<TARGET_FILE:motiondb_tests> "[realdata]" -w NoTests)
set_tests_properties(realdata PROPERTIES SKIP_REGULAR_EXPRESSION "${motiondb_realdata_skip}")

# Every CTest entry that runs motiondb_tests selects a TEST_CASE, and every TEST_CASE that is not
# hidden is selected by one (tools/check_ctest_entries.sh).
add_test(NAME ctest_entries
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DTEST_BINARY=$<TARGET_FILE:motiondb_tests> -DCTEST=${CMAKE_CTEST_COMMAND}
                 -P ${PROJECT_SOURCE_DIR}/tools/check_ctest_entries.cmake)

# The installed package, and nothing of the build tree, serves a project outside this tree: one
# install (a fixture), then tests/consumer's pipeline and doc/api.md's program against it.
set(motiondb_test_prefix ${PROJECT_BINARY_DIR}/test-install)
add_test(NAME install_package
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/consumer/install.sh ${PROJECT_BINARY_DIR}
                 ${motiondb_test_prefix})
set_tests_properties(install_package PROPERTIES FIXTURES_SETUP installed_package)
add_test(NAME install_consumer
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${motiondb_test_prefix}
                 ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test-consumer)
set_tests_properties(install_consumer PROPERTIES FIXTURES_REQUIRED installed_package
  PASS_REGULAR_EXPRESSION "imported 16 takes, model 1, [1-5] indices\nquery: [1-9][0-9]* of [0-9]+ segments matched by model 1, gesture vote [a-z-]+\nfill: [0-9]+ joints, [0-9]+ frames")
add_test(NAME installed_core
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/consumer/core_symbols.sh ${motiondb_test_prefix}
                 $<TARGET_FILE:motiondb_eval>)
set_tests_properties(installed_core PROPERTIES FIXTURES_REQUIRED installed_package
  PASS_REGULAR_EXPRESSION "in both: 0, evaluation names in core: 0, eval headers installed: 0")
add_test(NAME api_guide
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/consumer/api_guide.sh ${motiondb_test_prefix}
                 ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test-api-guide)
set_tests_properties(api_guide PROPERTIES FIXTURES_REQUIRED installed_package
  PASS_REGULAR_EXPRESSION "api guide: fill writes what motiondb query --synthesize writes")
include(cli/import_cli.cmake)
include(cli/evaluate_cli.cmake)
include(cli/verify_cli.cmake)
include(cli/query_cli.cmake)
include(cli/finger_evaluate_cli.cmake)
include(cli/store_files_cli.cmake)
add_subdirectory(consumers)
