// Helpers shared by the tests: where the real captures and fixtures live, small synthetic
// skeletons.
#ifndef MOTIONDB_TESTS_TEST_UTIL_H_
#define MOTIONDB_TESTS_TEST_UTIL_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>

#include "motiondb/motion.h"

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

// rows x cols standard-normal entries (std::mt19937 seeded with `seed`).
Eigen::MatrixXd normal_matrix(int rows, int cols, std::uint32_t seed);

}  // namespace motiondb::test

#endif  // MOTIONDB_TESTS_TEST_UTIL_H_
