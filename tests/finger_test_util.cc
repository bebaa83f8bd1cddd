#include "finger_test_util.h"

#include "motiondb/eval/generator.h"

namespace motiondb::test {

Motion joined_finger_take(int variation) {
  GeneratorOptions generator;
  generator.fps = 30;
  Motion take;
  for (int g = 0; g < 4; ++g) {
    const Motion one = generate_take(generator, g, variation).value().motion;
    if (g == 0) {
      take = one;
    } else {
      ChannelMatrix joined(take.num_frames() + one.num_frames(), take.channels.cols());
      joined << take.channels, one.channels;
      take.channels = joined;
    }
  }
  return take;
}

FingerEvaluationOptions small_finger_options() {
  FingerEvaluationOptions options;
  options.k = 3;
  options.spec.rbm.hidden = 16;
  options.spec.rbm.epochs = 2;
  options.spec.triplets.max_triplets = 200;
  options.finger.triplets_per_reference = 5;
  return options;
}

}  // namespace motiondb::test
