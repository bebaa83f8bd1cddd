# Third-party consumers of synthesized BVH: Blender's and assimp's importers must read what
# write_bvh produces (finger chains attached or mapped) with the expected joint and frame counts
# and the joints where our forward kinematics puts them. make_synth_bvh writes the files and a
# manifest (a CTest fixture); each checker is skipped (exit 77) where its tool is not installed.
add_executable(make_synth_bvh make_synth_bvh.cc ../test_util.cc)
target_include_directories(make_synth_bvh PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_definitions(make_synth_bvh PRIVATE
  MOTIONDB_TEST_DATA_DIR="${MOTIONDB_TEST_DATA_DIR}"
  MOTIONDB_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}/tests")
target_link_libraries(make_synth_bvh PRIVATE motiondb motiondb_warnings)

set(MOTIONDB_SYNTH_BVH_DIR ${CMAKE_CURRENT_BINARY_DIR}/synth_bvh)
add_test(NAME consumers_make_synth_bvh
         COMMAND make_synth_bvh ${MOTIONDB_SYNTH_BVH_DIR} ${MOTIONDB_TEST_DATA_DIR})
set_tests_properties(consumers_make_synth_bvh PROPERTIES FIXTURES_SETUP synth_bvh)

add_test(NAME consumers_blender
         COMMAND sh -c "command -v blender >/dev/null 2>&1 || { echo 'blender not installed: skipped'; exit 77; }; exec blender -b --factory-startup --python-exit-code 1 --python \"$0\" -- \"$1\""
                 ${CMAKE_CURRENT_SOURCE_DIR}/check_bvh_blender.py
                 ${MOTIONDB_SYNTH_BVH_DIR}/manifest.tsv)
set_tests_properties(consumers_blender PROPERTIES
  FIXTURES_REQUIRED synth_bvh SKIP_RETURN_CODE 77 TIMEOUT 300)

find_package(assimp CONFIG QUIET)
if(assimp_FOUND)
  add_executable(check_bvh_assimp check_bvh_assimp.cc)
  target_link_libraries(check_bvh_assimp PRIVATE assimp::assimp motiondb_warnings)
  add_test(NAME consumers_assimp
           COMMAND check_bvh_assimp ${MOTIONDB_SYNTH_BVH_DIR}/manifest.tsv)
else()
  add_test(NAME consumers_assimp
           COMMAND sh -c "echo 'assimp (libassimp-dev) not found when configuring: skipped'; exit 77")
endif()
set_tests_properties(consumers_assimp PROPERTIES
  FIXTURES_REQUIRED synth_bvh SKIP_RETURN_CODE 77)
