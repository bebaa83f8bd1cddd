// Helpers of the finger-protocol tests (finger_evaluation_test.cc, finger_takes_test.cc).
#ifndef MOTIONDB_TESTS_FINGER_TEST_UTIL_H_
#define MOTIONDB_TESTS_FINGER_TEST_UTIL_H_

#include "motiondb/eval/finger_evaluation.h"
#include "motiondb/motion.h"

namespace motiondb::test {

// Four generated gestures (30 fps, the generator's `variation`) one after another: a finger take
// of about 15 s whose fingers move.
Motion joined_finger_take(int variation = 1);
// Finger-protocol options small enough for unit tests: k 3, 16 hidden units, 2 epochs, few
// triplets.
FingerEvaluationOptions small_finger_options();

}  // namespace motiondb::test

#endif  // MOTIONDB_TESTS_FINGER_TEST_UTIL_H_
