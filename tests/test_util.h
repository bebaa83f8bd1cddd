// Helpers shared by the tests: where the real captures and fixtures live, small synthetic
// skeletons and rigs, SQL on a store file behind the library's back, counting in text.
#ifndef MOTIONDB_TESTS_TEST_UTIL_H_
#define MOTIONDB_TESTS_TEST_UTIL_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "motiondb/eval/generator.h"
#include "motiondb/hand_rig.h"
#include "motiondb/model_spec.h"
#include "motiondb/motion.h"
#include "motiondb/store.h"

namespace motiondb::test {

// ../shared/data (the MOTIONDB_TEST_DATA_DIR cache variable), or MOTIONDB_TEST_DATA_DIR from the
// environment when set and not empty (as tests/run_realdata.sh reads it). [realdata] tests run
// only where it exists.
std::filesystem::path data_dir();
// tests/ in the source tree (fixtures live in tests/bad_input/, tests/golden/).
std::filesystem::path source_dir();
std::string read_file(const std::filesystem::path& path);
// A fresh empty directory under the system temp dir, removed when the test process exits.
std::filesystem::path temp_dir(const std::string& name);

// A small two-armed skeleton with finger chains on the right hand, ZYX rotations, root with 6
// channels: Hips > Spine > {RightArm > RightForeArm > RightHand > RightHandIndex1.., LeftArm ...}.
Skeleton test_skeleton();
// Random smooth motion on a skeleton, reproducible from the seed.
Motion random_motion(const Skeleton& skeleton, int frames, std::uint32_t seed);

// The structure of an SVG document for golden files: one line per element start tag, indented by
// nesting depth, with the element name and only its class and data-* attributes (in document
// order); text, coordinates and styling are left out, so the file pins what is drawn, not where.
std::string svg_structure(const std::string& svg);
// Compares `actual` with the golden file tests/golden/<name>; MOTIONDB_UPDATE_GOLDEN=1 rewrites
// the file instead. Returns "" when equal, else the first differing line of each.
std::string golden_difference(const std::string& name, const std::string& actual);

// The rig find_hand_rig finds for `skeleton` (a failed REQUIRE if it finds none).
HandRig rig_of(const Skeleton& skeleton);
// How many times `needle` occurs in `text`, overlapping occurrences included.
int count_of(const std::string& text, const std::string& needle);

// `text`, a BVH written up to its "Frame Time:" line, with `frames` rows of `channels` zeros
// appended (every joint at rest), parsed as `name` (a failed REQUIRE if it does not parse).
Motion parse_at_rest(std::string text, int frames, int channels, const std::string& name);

// A rig of the arms only (shoulder, elbow, wrist: <Side>Arm, <Side>ForeArm, <Side>Hand), no
// fingers.
HandRig arm_rig(const Skeleton& skeleton);

// Runs SQL on a store file behind the library's back, to build damaged or foreign stores (a failed
// REQUIRE, with SQLite's message, if it fails).
void raw_sql(const std::filesystem::path& path, const std::string& sql);
// Undoes migrations 7 (gesture instances, segment.rest_frames, the audit views) and 8 (instance
// calibration) on a store file, leaving its schema at version 6 for the tests of older stores;
// their schema_migration rows stay for the caller to delete with those of the versions it undoes.
void undo_versions_after_6(const std::filesystem::path& path);
// Every row of a query on a store file, columns joined by '|' (NULL as "NULL").
std::vector<std::string> query_rows(const std::filesystem::path& path, const std::string& sql);

// rows x cols standard-normal entries (std::mt19937 seeded with `seed`).
Eigen::MatrixXd normal_matrix(int rows, int cols, std::uint32_t seed);

// A store of `variations` x 8 gestures of the default generator at 60 fps (labelled or not),
// segmented as import segments, in a fresh temporary folder (test_util_catch.cc).
struct GeneratedStore {
  std::filesystem::path path;
  Store store;
  std::vector<GeneratedTake> takes;
};
GeneratedStore generated_store(int variations, bool labelled);

// The finger-motion preset (model_spec.h): the paper's 69 features and uniform triplets as first
// configured, RBM hidden units only, no inner folds. Quick to train on the tests' small sets.
ModelSpec simple_spec();

// simple_spec() small enough for unit tests: 16 hidden units, 5 epochs, 2000 triplets, 200
// solver passes.
ModelSpec quick_spec();

// The paper preset applied to the default model.
ModelSpec paper_spec();

}  // namespace motiondb::test

#endif  // MOTIONDB_TESTS_TEST_UTIL_H_
