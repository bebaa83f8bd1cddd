// Private to libmotiondb: the parts of the default gesture set's generator (generator.h) that its
// three files share. generator_gestures.cc keys each gesture type as arm poses in right-arm space
// (hand shapes, phase timing, the gesture table); generator_arm.cc builds the skeleton and turns a
// pose into joint rotations (two-bone IK, fingers, the thumb's opposition); generator.cc makes one
// take from them (timing, noise, channels, phase labels) and writes the set.
#ifndef MOTIONDB_SRC_GENERATOR_INTERNAL_H_
#define MOTIONDB_SRC_GENERATOR_INTERNAL_H_

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <vector>

#include "motiondb/motion.h"

namespace motiondb::generator_internal {

using Eigen::AngleAxisd;
using Eigen::Quaterniond;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr int kLeft = 0;
constexpr int kRight = 1;
constexpr int kFingers = 5;

inline double radians(double degrees) { return degrees * kPi / 180.0; }

// SplitMix64: small, fast and the same on every platform (std::*_distribution is not).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int between(int lo, int hi) { return lo + static_cast<int>(next() % (hi - lo + 1)); }
  bool chance(double p) { return uniform() < p; }
  Rng fork() { return Rng(next()); }

 private:
  std::uint64_t state_;
};

// --- The skeleton (right-side offsets; the left side mirrors x): generator_arm.cc ---

struct FingerGeometry {
  Vector3d base;                 // offset of joint 1 from the hand
  Vector3d direction;            // bone direction of joints 2, 3 and the tip in the joint frames
  std::array<double, 3> length;  // joint1->joint2, joint2->joint3, joint3->tip
};
const std::array<FingerGeometry, kFingers>& finger_geometry();

const Vector3d kClavicleOffset(-3, 12, 0);  // RightShoulder from Spine2
const Vector3d kUpperArmOffset(-14, 0, 0);  // RightArm from RightShoulder
const Vector3d kForeArmOffset(-28, 0, 0);   // RightForeArm from RightArm
const Vector3d kHandOffset(-25, 0, 0);      // RightHand from RightForeArm
constexpr double kHipsHeight = 95.0;

struct ArmJoints {
  int clavicle = -1, upper = -1, fore = -1, hand = -1;
  std::array<std::array<int, 3>, kFingers> fingers{};
};

struct Body {
  Skeleton skeleton;
  int hips = -1, spine = -1, spine1 = -1, spine2 = -1, neck = -1, head = -1;
  std::array<ArmJoints, 2> arms;  // [kLeft], [kRight]
  std::array<int, 2> upleg{}, leg{}, foot{}, toe{};
};
Body build_body();

// --- Poses in right-arm space: generator_gestures.cc ---

struct HandShape {
  std::array<double, kFingers> curl{};  // 0 straight .. 1 fist; thumb first
  double spread = 0;                    // finger abduction at the index, radians
  double thumb_abduct = 0;              // radians, away from the index
  double oppose_index = 0;              // 0..1: the thumb tip is drawn to the index tip
  double oppose_middle = 0;             // 0..1: ... to the middle finger tip
};

struct ArmPose {
  Vector3d wrist = Vector3d::Zero();  // cm, from the rest shoulder joint, chest axes
  double swivel = 0;     // elbow rotation about the shoulder-wrist line, radians (+ = raised)
  double twist = 0;      // palm roll about the forearm, radians: 0 palm to the body's midline
                         // (thumb up), +pi/2 palm up, -pi/2 palm down
  double flex = 0;       // wrist palmar flexion, radians (negative = extension)
  double deviation = 0;  // wrist radial(+)/ulnar(-) deviation, radians
  double shrug = 0;      // clavicle elevation, radians
  HandShape hand;
};

struct Key {
  double time = 0;
  ArmPose pose;
};

HandShape mix(const HandShape& a, const HandShape& b, double w);
ArmPose mix(const ArmPose& a, const ArmPose& b, double w);
// Minimum-jerk blend between consecutive keys: zero velocity and acceleration at every key.
ArmPose evaluate(const std::vector<Key>& keys, double t);
// The idle hand shape (curl: thumb, index, middle, ring, pinky), and the arm at rest holding it.
HandShape relaxed_hand();
ArmPose rest_pose_of(const HandShape& hand);
// The shape with a little random curl, spread and thumb abduction.
HandShape jittered(const HandShape& s, Rng& rng);

// What varies from take to take (timing is shared by both arms of a two-handed take).
struct TakeParams {
  double amplitude = 1;  // scales stroke displacements
  double speed = 1;      // divides phase durations
  Vector3d offset;       // cm, added to every gesture position
  int repetitions = 1;   // stroke repetitions for the repeating types
  double rest0 = 0, preparation = 0, hold = 0, retraction = 0, rest1 = 0;
  double beat = 0;  // seconds per stroke key
};

struct GestureKeys {
  ArmPose preparation;           // reached at the end of the preparation phase
  std::vector<ArmPose> strokes;  // reached one per beat; the last is held
};
// The gesture's keys. `rng` jitters positions and shapes a little (differs between two arms).
GestureKeys gesture_keys(int gesture, const TakeParams& p, Rng& rng);

// Per gesture: probability of a two-handed take, repetition range, seconds per stroke key.
struct GestureStyle {
  const char* name;
  double two_handed;
  int min_reps, max_reps;
  double beat;
};
// The eight gesture types in gesture_types() order.
const std::array<GestureStyle, 8>& styles();

// --- Poses -> joint rotations (right-arm space; mirrored for the left arm): generator_arm.cc ---

struct ArmRotations {
  Quaterniond clavicle, upper, fore, hand;
  std::array<std::array<Quaterniond, 3>, kFingers> fingers;
};

Quaterniond axis_angle(double angle, const Vector3d& axis);
ArmRotations solve_arm(const ArmPose& pose);
// The mirror image (x -> -x) of a rotation.
Quaterniond mirror(const Quaterniond& q);
// ZYX Euler angles (R = Rz(a) Ry(b) Rx(c)) nearest to `previous`, so channels stay continuous.
Vector3d zyx_near(const Quaterniond& q, const Vector3d& previous);

}  // namespace motiondb::generator_internal

#endif  // MOTIONDB_SRC_GENERATOR_INTERNAL_H_
