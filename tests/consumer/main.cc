// Parses a BVH text with the installed library and prints what it found.
#include <iostream>

#include "motiondb/bvh.h"
#include "motiondb/kinematics.h"

int main() {
  const char* text =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition "
      "Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation "
      "Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 1\n"
      "Frame Time: 0.0333333\n0 90 0 0 0 0 0 0 0\n";
  const motiondb::Result<motiondb::Motion> motion = motiondb::parse_bvh(text, "inline.bvh");
  if (!motion.ok()) {
    std::cerr << motion.error().to_string() << "\n";
    return 1;
  }
  const motiondb::PoseTrack poses = motiondb::forward_kinematics(motion.value());
  std::cout << "joints " << motion.value().skeleton.num_joints() << " frames "
            << motion.value().num_frames() << " head_y " << poses.position(0, 2).y() << "\n";
  return poses.position(0, 2).y() == 105.0 ? 0 : 1;
}
