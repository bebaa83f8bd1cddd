// The default gesture set. Each take is keyed in "right-arm space" (the chest frame, origin at the
// right shoulder joint's rest position, +X to the body's left, +Y up, +Z forward): a gesture is a
// list of arm poses (wrist target, elbow swivel, forearm twist, wrist flexion, clavicle shrug, hand
// shape) reached at phase boundaries, interpolated with minimum-jerk blends, so the wrist stops at
// every key as in real gesture phases. A two-bone IK turns each pose into joint rotations; the left
// arm is the mirror image of its own right-arm-space keys.
#include "motiondb/generator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <system_error>
#include <utility>

#include "motiondb/bvh.h"
#include "motiondb/file_io.h"

namespace motiondb {

namespace {

using Eigen::AngleAxisd;
using Eigen::Quaterniond;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr int kLeft = 0;
constexpr int kRight = 1;
constexpr int kFingers = 5;

double radians(double degrees) { return degrees * kPi / 180.0; }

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

// A smooth random signal: three sinusoids of random frequency in [f_lo, f_hi] Hz and phase whose
// amplitudes sum to `amplitude`.
struct Wobble {
  std::array<double, 3> amp{}, freq{}, phase{};

  static Wobble make(Rng& rng, double amplitude, double f_lo, double f_hi) {
    Wobble w;
    const double share[3] = {0.6, 0.3, 0.1};
    for (int i = 0; i < 3; ++i) {
      w.amp[i] = amplitude * share[i];
      w.freq[i] = rng.uniform(f_lo, f_hi);
      w.phase[i] = rng.uniform(0.0, 2 * kPi);
    }
    return w;
  }
  double at(double t) const {
    double sum = 0;
    for (int i = 0; i < 3; ++i) sum += amp[i] * std::sin(2 * kPi * freq[i] * t + phase[i]);
    return sum;
  }
};

// ---------------------------------------------------------------------------------------------
// The skeleton (right-side offsets; the left side mirrors x).

struct FingerGeometry {
  Vector3d base;                 // offset of joint 1 from the hand
  Vector3d direction;            // bone direction of joints 2, 3 and the tip in the joint frames
  std::array<double, 3> length;  // joint1->joint2, joint2->joint3, joint3->tip
};

const std::array<FingerGeometry, kFingers>& finger_geometry() {
  static const std::array<FingerGeometry, kFingers> fingers = {{
      {{-2.6, -1.6, 2.8}, Vector3d(-1.0, -0.25, 1.0).normalized(), {4.2, 3.3, 2.6}},
      {{-9.5, 0.0, 2.4}, {-1, 0, 0}, {4.0, 2.8, 2.3}},
      {{-9.8, 0.2, 0.4}, {-1, 0, 0}, {4.4, 3.1, 2.5}},
      {{-9.2, 0.0, -1.6}, {-1, 0, 0}, {4.1, 2.9, 2.3}},
      {{-8.4, -0.3, -3.4}, {-1, 0, 0}, {3.3, 2.2, 2.0}},
  }};
  return fingers;
}

const Vector3d kClavicleOffset(-3, 12, 0);  // RightShoulder from Spine2
const Vector3d kUpperArmOffset(-14, 0, 0);  // RightArm from RightShoulder
const Vector3d kForeArmOffset(-28, 0, 0);   // RightForeArm from RightArm
const Vector3d kHandOffset(-25, 0, 0);      // RightHand from RightForeArm
const double kHipsHeight = 95.0;

const char* const kFingerNames[kFingers] = {"Thumb", "Index", "Middle", "Ring", "Pinky"};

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

class SkeletonBuilder {
 public:
  explicit SkeletonBuilder(Skeleton* skeleton) : skeleton_(skeleton) {}

  int joint(const std::string& name, int parent, const Vector3d& offset) {
    Joint joint;
    joint.name = name;
    joint.parent = parent;
    joint.offset = offset;
    if (parent < 0) {
      joint.channels = {ChannelType::kXposition, ChannelType::kYposition, ChannelType::kZposition};
    }
    for (ChannelType c :
         {ChannelType::kZrotation, ChannelType::kYrotation, ChannelType::kXrotation}) {
      joint.channels.push_back(c);
    }
    joint.first_channel = column_;
    column_ += static_cast<int>(joint.channels.size());
    skeleton_->joints.push_back(std::move(joint));
    return skeleton_->num_joints() - 1;
  }

  void end_site(int parent, const Vector3d& offset) {
    Joint joint;
    joint.parent = parent;
    joint.offset = offset;
    joint.end_site = true;
    joint.first_channel = column_;
    skeleton_->joints.push_back(std::move(joint));
  }

 private:
  Skeleton* skeleton_;
  int column_ = 0;
};

Vector3d mirrored(const Vector3d& v, int side) {
  return side == kLeft ? Vector3d(-v.x(), v.y(), v.z()) : v;
}

void build_arm(SkeletonBuilder& b, Body* body, int side) {
  const std::string s = side == kLeft ? "Left" : "Right";
  ArmJoints& arm = body->arms[side];
  arm.clavicle = b.joint(s + "Shoulder", body->spine2, mirrored(kClavicleOffset, side));
  arm.upper = b.joint(s + "Arm", arm.clavicle, mirrored(kUpperArmOffset, side));
  arm.fore = b.joint(s + "ForeArm", arm.upper, mirrored(kForeArmOffset, side));
  arm.hand = b.joint(s + "Hand", arm.fore, mirrored(kHandOffset, side));
  for (int f = 0; f < kFingers; ++f) {
    const FingerGeometry& g = finger_geometry()[f];
    int parent = arm.hand;
    for (int k = 0; k < 3; ++k) {
      const Vector3d offset = k == 0 ? g.base : Vector3d(g.direction * g.length[k - 1]);
      parent = b.joint(s + "Hand" + kFingerNames[f] + std::to_string(k + 1), parent,
                       mirrored(offset, side));
      arm.fingers[f][k] = parent;
    }
    b.end_site(parent, mirrored(g.direction * g.length[2], side));
  }
}

void build_leg(SkeletonBuilder& b, Body* body, int side) {
  const std::string s = side == kLeft ? "Left" : "Right";
  body->upleg[side] = b.joint(s + "UpLeg", body->hips, mirrored({-9, -3, 0}, side));
  body->leg[side] = b.joint(s + "Leg", body->upleg[side], {0, -42, 0});
  body->foot[side] = b.joint(s + "Foot", body->leg[side], {0, -42, 0});
  body->toe[side] = b.joint(s + "ToeBase", body->foot[side], {0, -6, 13});
  b.end_site(body->toe[side], {0, 0, 5});
}

Body build_body() {
  Body body;
  body.skeleton.name = "motiondb_gesture_skeleton";
  body.skeleton.metres_per_unit = 0.01;
  SkeletonBuilder b(&body.skeleton);
  body.hips = b.joint("Hips", -1, {0, kHipsHeight, 0});
  body.spine = b.joint("Spine", body.hips, {0, 9, -1});
  body.spine1 = b.joint("Spine1", body.spine, {0, 10, 0});
  body.spine2 = b.joint("Spine2", body.spine1, {0, 11, 0});
  body.neck = b.joint("Neck", body.spine2, {0, 16, 0});
  body.head = b.joint("Head", body.neck, {0, 9, 0});
  b.end_site(body.head, {0, 17, 0});
  build_arm(b, &body, kRight);
  build_arm(b, &body, kLeft);
  build_leg(b, &body, kRight);
  build_leg(b, &body, kLeft);
  return body;
}

// ---------------------------------------------------------------------------------------------
// Poses in right-arm space.

struct HandShape {
  std::array<double, kFingers> curl{};  // 0 straight .. 1 fist; thumb first
  double spread = 0;                    // finger abduction at the index, radians
  double thumb_abduct = 0;              // radians, away from the index
  double oppose_index = 0;              // 0..1: the thumb tip is drawn to the index tip
  double oppose_middle = 0;             // 0..1: ... to the middle finger tip
};

HandShape mix(const HandShape& a, const HandShape& b, double w) {
  HandShape out;
  for (int f = 0; f < kFingers; ++f) out.curl[f] = a.curl[f] + w * (b.curl[f] - a.curl[f]);
  out.spread = a.spread + w * (b.spread - a.spread);
  out.thumb_abduct = a.thumb_abduct + w * (b.thumb_abduct - a.thumb_abduct);
  out.oppose_index = a.oppose_index + w * (b.oppose_index - a.oppose_index);
  out.oppose_middle = a.oppose_middle + w * (b.oppose_middle - a.oppose_middle);
  return out;
}

HandShape shape(std::array<double, kFingers> curl, double spread, double thumb_abduct,
                double oppose_index = 0, double oppose_middle = 0) {
  HandShape s;
  s.curl = curl;
  s.spread = spread;
  s.thumb_abduct = thumb_abduct;
  s.oppose_index = oppose_index;
  s.oppose_middle = oppose_middle;
  return s;
}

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

ArmPose mix(const ArmPose& a, const ArmPose& b, double w) {
  ArmPose out;
  out.wrist = a.wrist + w * (b.wrist - a.wrist);
  out.swivel = a.swivel + w * (b.swivel - a.swivel);
  out.twist = a.twist + w * (b.twist - a.twist);
  out.flex = a.flex + w * (b.flex - a.flex);
  out.deviation = a.deviation + w * (b.deviation - a.deviation);
  out.shrug = a.shrug + w * (b.shrug - a.shrug);
  out.hand = mix(a.hand, b.hand, w);
  return out;
}

struct Key {
  double time = 0;
  ArmPose pose;
};

// Minimum-jerk blend between consecutive keys: zero velocity and acceleration at every key.
ArmPose evaluate(const std::vector<Key>& keys, double t) {
  if (t <= keys.front().time) return keys.front().pose;
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    const Key& a = keys[i];
    const Key& b = keys[i + 1];
    if (t >= b.time) continue;
    const double span = b.time - a.time;
    const double u = span > 0 ? (t - a.time) / span : 1.0;
    const double w = u * u * u * (10 + u * (-15 + 6 * u));
    return mix(a.pose, b.pose, w);
  }
  return keys.back().pose;
}

// Hand shapes of the gesture types (curl: thumb, index, middle, ring, pinky).
HandShape relaxed_hand() { return shape({0.30, 0.25, 0.32, 0.38, 0.45}, 0.05, 0.10); }

HandShape gesture_hand(int gesture) {
  switch (gesture) {
    case 0:  // attention: index raised, the others curled, thumb over the middle finger
      return shape({0.50, 0.00, 0.90, 0.95, 0.95}, 0.00, -0.10, 0.0, 0.7);
    case 1:  // big: spread fingers
      return shape({0.00, 0.00, 0.02, 0.05, 0.05}, 0.35, 0.60);
    case 2:  // doubt-shrug: palms up, relaxed and a little open
      return shape({0.15, 0.15, 0.20, 0.25, 0.30}, 0.15, 0.30);
    case 3:  // ok: thumb-index ring
      return shape({0.40, 0.55, 0.15, 0.20, 0.25}, 0.12, 0.00, 1.0, 0.0);
    case 4:  // palm-presentation: open flat hand
      return shape({0.05, 0.03, 0.03, 0.05, 0.08}, 0.10, 0.35);
    case 5:  // small: pinched fingers
      return shape({0.40, 0.50, 0.55, 0.70, 0.80}, 0.00, 0.00, 0.6, 0.4);
    case 6:  // turn: relaxed curl
      return shape({0.30, 0.35, 0.45, 0.50, 0.55}, 0.08, 0.10);
    default:  // wipe: flat hand, fingers together, thumb alongside
      return shape({0.05, 0.02, 0.02, 0.02, 0.03}, -0.03, -0.40);
  }
}

ArmPose rest_pose_of(const HandShape& hand) {
  ArmPose rest;
  rest.wrist = Vector3d(-6, -49, 5);
  rest.twist = -0.1;
  rest.flex = 0.05;
  rest.hand = hand;
  return rest;
}

// What varies from take to take (timing is shared by both arms of a two-handed take).
struct TakeParams {
  double amplitude = 1;  // scales stroke displacements
  double speed = 1;      // divides phase durations
  Vector3d offset;       // cm, added to every gesture position
  int repetitions = 1;   // stroke repetitions for the repeating types
  double rest0 = 0, preparation = 0, hold = 0, retraction = 0, rest1 = 0;
  double beat = 0;  // seconds per stroke key
};

ArmPose pose_at(const Vector3d& wrist, double twist, double flex, double swivel,
                const HandShape& hand) {
  ArmPose p;
  p.wrist = wrist;
  p.twist = twist;
  p.flex = flex;
  p.swivel = swivel;
  p.hand = hand;
  return p;
}

struct GestureKeys {
  ArmPose preparation;           // reached at the end of the preparation phase
  std::vector<ArmPose> strokes;  // reached one per beat; the last is held
};

HandShape jittered(const HandShape& s, Rng& rng) {
  HandShape out = s;
  for (double& c : out.curl) c = std::clamp(c + rng.uniform(-0.06, 0.06), 0.0, 1.0);
  out.spread += rng.uniform(-0.04, 0.04);
  out.thumb_abduct += rng.uniform(-0.08, 0.08);
  return out;
}

// The gesture's keys. `rng` jitters positions and shapes a little (differs between two arms).
GestureKeys gesture_keys(int gesture, const TakeParams& p, Rng& rng) {
  const double a = p.amplitude;
  const Vector3d rest = rest_pose_of(relaxed_hand()).wrist;
  auto place = [&](const Vector3d& w) {
    const Vector3d jitter(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    return Vector3d(rest + (w - rest) * (1 + 0.5 * (a - 1)) + p.offset + jitter);
  };
  const HandShape hand = jittered(gesture_hand(gesture), rng);
  const HandShape relaxed = relaxed_hand();
  GestureKeys k;
  auto repeat = [&](const ArmPose& out) {
    for (int r = 0; r < p.repetitions; ++r) {
      k.strokes.push_back(out);
      k.strokes.push_back(k.preparation);
    }
  };
  switch (gesture) {
    case 0: {  // attention: hand raised in front, small forward beats
      k.preparation = pose_at(place({-14, -7, 28}), -0.6, -0.25, 0.3, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(0, 4, 5);
      out.flex = -0.35;
      repeat(out);
      break;
    }
    case 1: {  // big: hands sweep from the centre out wide
      k.preparation = pose_at(place({-10, -22, 30}), 0.3, 0.0, 0.1, mix(relaxed, hand, 0.4));
      ArmPose out = pose_at(Vector3d::Zero(), 0.8, -0.1, 0.5, hand);
      out.wrist = k.preparation.wrist + a * (place({-44, -5, 16}) - k.preparation.wrist);
      k.strokes.push_back(out);
      break;
    }
    case 2: {  // doubt-shrug: forearms out, palms up, shoulders raised
      k.preparation = pose_at(place({-20, -30, 16}), 1.4, -0.2, 0.2, mix(relaxed, hand, 0.6));
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(-10, 4, 3);
      out.shrug = 0.22 * a;
      out.twist = 1.6;
      out.flex = -0.3;
      out.hand = hand;
      k.strokes.push_back(out);
      break;
    }
    case 3: {  // ok: ring held in front of the chest, downward beats
      k.preparation = pose_at(place({-10, -20, 30}), -0.2, 0.1, 0.15, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(0, -6, 2);
      out.flex = 0.25;
      out.hand.curl[1] += 0.05;
      repeat(out);
      break;
    }
    case 4: {  // palm-presentation: the open hand moves forward and out, palm up
      k.preparation = pose_at(place({-14, -30, 22}), 0.9, 0.0, 0.1, mix(relaxed, hand, 0.5));
      ArmPose out = pose_at(k.preparation.wrist + a * Vector3d(-8, 4, 12), 1.45, -0.15, 0.1, hand);
      k.strokes.push_back(out);
      break;
    }
    case 5: {  // small: pinched fingers near the chest, tiny precise beats
      k.preparation = pose_at(place({-4, -18, 26}), -0.5, 0.2, 0.1, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(1.5, -2.5, 1.5);
      for (int f = 0; f < kFingers; ++f) out.hand.curl[f] = std::min(1.0, out.hand.curl[f] + 0.08);
      repeat(out);
      break;
    }
    case 6: {  // turn: the wrist rotates back and forth with a small circling path
      k.preparation = pose_at(place({-14, -24, 32}), -0.6, 0.0, 0.15, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(-4, 3, 2);
      out.twist = -0.6 + 1.5 * a;
      out.deviation = 0.15;
      repeat(out);
      break;
    }
    default: {  // wipe: flat hand, palm down, sweeping sideways
      k.preparation = pose_at(place({-2, -24, 34}), -1.45, 0.0, 0.3, hand);
      ArmPose out = k.preparation;
      out.wrist += a * Vector3d(-42, 2, -6);
      k.strokes.push_back(out);
      for (int r = 1; r < p.repetitions; ++r) {
        k.strokes.push_back(k.preparation);
        k.strokes.push_back(out);
      }
      break;
    }
  }
  return k;
}

// Per gesture: probability of a two-handed take, repetition range, seconds per stroke key.
struct GestureStyle {
  const char* name;
  double two_handed;
  int min_reps, max_reps;
  double beat;
};

const std::array<GestureStyle, 8>& styles() {
  static const std::array<GestureStyle, 8> table = {{
      {"attention", 0.0, 1, 2, 0.25},
      {"big", 0.75, 1, 1, 0.60},
      {"doubt-shrug", 1.0, 1, 1, 0.45},
      {"ok", 0.0, 2, 3, 0.22},
      {"palm-presentation", 0.35, 1, 1, 0.55},
      {"small", 0.0, 2, 4, 0.18},
      {"turn", 0.2, 2, 3, 0.40},
      {"wipe", 0.3, 1, 2, 0.45},
  }};
  return table;
}

// ---------------------------------------------------------------------------------------------
// Poses -> joint rotations (right-arm space; mirrored for the left arm).

struct ArmRotations {
  Quaterniond clavicle, upper, fore, hand;
  std::array<std::array<Quaterniond, 3>, kFingers> fingers;
};

Quaterniond axis_angle(double angle, const Vector3d& axis) {
  return Quaterniond(AngleAxisd(angle, axis.normalized()));
}

Vector3d finger_tip(const FingerGeometry& g, const std::array<Quaterniond, 3>& r) {
  const Vector3d tip = g.direction * g.length[2];
  const Vector3d j3 = g.direction * g.length[1] + r[2] * tip;
  const Vector3d j2 = g.direction * g.length[0] + r[1] * j3;
  return g.base + r[0] * j2;
}

std::array<Quaterniond, 3> finger_rotations(int f, const HandShape& s) {
  static const double kMaxFlex[3] = {radians(80), radians(100), radians(70)};
  static const double kSpreadShare[kFingers] = {0.0, 1.0, 0.2, -0.5, -1.0};
  std::array<Quaterniond, 3> r;
  for (int k = 0; k < 3; ++k) r[k] = axis_angle(s.curl[f] * kMaxFlex[k], Vector3d::UnitZ());
  r[0] = axis_angle(s.spread * kSpreadShare[f], Vector3d::UnitY()) * r[0];
  return r;
}

// The thumb: natural curl and abduction, drawn towards the index/middle tips by opposition. With
// full opposition the thumb's flexion is chosen (bisection) so that its tip reaches the target.
std::array<Quaterniond, 3> thumb_rotations(const HandShape& s,
                                           const std::array<Vector3d, kFingers>& tips) {
  const FingerGeometry& g = finger_geometry()[0];
  const Vector3d flex_axis = Vector3d(g.direction.z(), 0, -g.direction.x()).normalized();
  auto curled = [&](double c) {
    return std::array<Quaterniond, 3>{axis_angle(c * radians(30), flex_axis),
                                      axis_angle(c * radians(45), flex_axis),
                                      axis_angle(c * radians(60), flex_axis)};
  };
  std::array<Quaterniond, 3> natural = curled(s.curl[0]);
  natural[0] = axis_angle(s.thumb_abduct, Vector3d::UnitY()) * natural[0];
  const double weight = s.oppose_index + s.oppose_middle;
  if (weight < 1e-6) return natural;

  const Vector3d target = (s.oppose_index * tips[1] + s.oppose_middle * tips[2]) / weight;
  auto tip_from_joint1 = [&](double c) {
    std::array<Quaterniond, 3> r = curled(c);
    r[0] = Quaterniond::Identity();
    return Vector3d(finger_tip(g, r) - g.base);
  };
  // A target near the straight thumb's length saturates smoothly (as the arm's reach does).
  const double straight = tip_from_joint1(0).norm();
  const double knee = 0.85 * straight, longest = 0.97 * straight;
  double reach = (target - g.base).norm();
  if (reach > knee) reach = knee + (longest - knee) * std::tanh((reach - knee) / (longest - knee));
  double lo = 0.0, hi = 1.5;  // |tip| shrinks as c grows
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (tip_from_joint1(mid).norm() > reach ? lo : hi) = mid;
  }
  const double c = 0.5 * (lo + hi);
  const Quaterniond aim = Quaterniond::FromTwoVectors(tip_from_joint1(c), target - g.base);
  const double alpha = std::min(weight, 1.0);
  const std::array<Quaterniond, 3> aimed = curled(s.curl[0] + alpha * (c - s.curl[0]));
  return {natural[0].slerp(alpha, aim), aimed[1], aimed[2]};
}

ArmRotations solve_arm(const ArmPose& pose) {
  ArmRotations out;
  // Clavicle elevation: turns the -X bone upwards.
  out.clavicle = axis_angle(-pose.shrug, Vector3d::UnitZ());
  // The wrist target in the upper arm's parent frame, origin at the shoulder joint.
  const Vector3d shoulder_rest = kClavicleOffset + kUpperArmOffset;
  const Vector3d w =
      out.clavicle.conjugate() * (shoulder_rest + pose.wrist - kClavicleOffset) - kUpperArmOffset;
  const double l1 = kForeArmOffset.norm();
  const double l2 = kHandOffset.norm();
  // Targets near or beyond full reach saturate smoothly: a hard clamp would make the elbow snap
  // (its angle goes with the square root of the distance to full extension).
  const double knee = 0.88 * (l1 + l2), longest = 0.975 * (l1 + l2);
  double reach = std::max(w.norm(), std::abs(l1 - l2) + 1.0);
  if (reach > knee) reach = knee + (longest - knee) * std::tanh((reach - knee) / (longest - knee));
  const Vector3d dir = w.norm() > 1e-9 ? Vector3d(w.normalized()) : Vector3d(0, -1, 0);

  const double cos_inner =
      std::clamp((l1 * l1 + l2 * l2 - reach * reach) / (2 * l1 * l2), -1.0, 1.0);
  // The elbow bends the -X bone towards -Y (the palm side of the rest pose). A hinge about the
  // first Euler axis (Z) keeps the ZYX channels free of gimbal lock at 90 degrees of flexion.
  out.fore = axis_angle(kPi - std::acos(cos_inner), Vector3d::UnitZ());
  const Vector3d wrist_local = kForeArmOffset + out.fore * kHandOffset;
  const Quaterniond align = Quaterniond::FromTwoVectors(wrist_local, dir);

  // Turn about the shoulder-wrist line so that the elbow points to the pole (back, down, out).
  const Vector3d pole = Vector3d(-0.25, -0.6, -0.75).normalized();
  const Vector3d elbow = align * kForeArmOffset;
  const Vector3d e = elbow - elbow.dot(dir) * dir;
  const Vector3d q = pole - pole.dot(dir) * dir;
  const double to_pole = std::atan2(dir.dot(e.cross(q)), e.dot(q));
  out.upper = axis_angle(to_pole - pose.swivel, dir) * align;

  // Twist is measured from "thumb up" in the chest frame, not from the elbow plane: the palm of
  // twist 0 faces the body's midline (+X here), whatever the elbow does.
  const Quaterniond forearm = out.upper * out.fore;
  const Vector3d along = forearm * Vector3d(-1, 0, 0);
  Vector3d medial = Vector3d::UnitX() - Vector3d::UnitX().dot(along) * along;
  if (medial.norm() < 1e-3) medial = Vector3d::UnitY() - Vector3d::UnitY().dot(along) * along;
  medial.normalize();
  const Vector3d wanted =
      std::cos(pose.twist) * medial + std::sin(pose.twist) * along.cross(medial);
  const Vector3d palm = forearm * Vector3d(0, -1, 0);
  const double turn = std::atan2(along.dot(palm.cross(wanted)), palm.dot(wanted));
  out.hand = axis_angle(-turn, Vector3d::UnitX()) * axis_angle(pose.flex, Vector3d::UnitZ()) *
             axis_angle(pose.deviation, Vector3d::UnitY());

  std::array<Vector3d, kFingers> tips;
  for (int f = 1; f < kFingers; ++f) {
    out.fingers[f] = finger_rotations(f, pose.hand);
    tips[f] = finger_tip(finger_geometry()[f], out.fingers[f]);
  }
  out.fingers[0] = thumb_rotations(pose.hand, tips);
  return out;
}

// The mirror image (x -> -x) of a rotation.
Quaterniond mirror(const Quaterniond& q) { return Quaterniond(q.w(), q.x(), -q.y(), -q.z()); }

// ZYX Euler angles (R = Rz(a) Ry(b) Rx(c)) nearest to `previous`, so channels stay continuous.
Vector3d zyx_near(const Quaterniond& q, const Vector3d& previous) {
  const Eigen::Matrix3d m = q.normalized().toRotationMatrix();
  const double b = std::asin(std::clamp(-m(2, 0), -1.0, 1.0));
  const Vector3d first(std::atan2(m(1, 0), m(0, 0)), b, std::atan2(m(2, 1), m(2, 2)));
  const Vector3d second(first[0] + kPi, kPi - first[1], first[2] + kPi);
  auto unwrap = [&](Vector3d angles) {
    for (int i = 0; i < 3; ++i) {
      angles[i] -= 2 * kPi * std::round((angles[i] - previous[i]) / (2 * kPi));
    }
    return angles;
  };
  const Vector3d x = unwrap(first);
  const Vector3d y = unwrap(second);
  return (x - previous).squaredNorm() <= (y - previous).squaredNorm() ? x : y;
}

// ---------------------------------------------------------------------------------------------
// One take.

struct ArmNoise {
  Wobble x, y, z, twist, flex;
  std::array<Wobble, kFingers> curl;
  Wobble spread;

  static ArmNoise make(Rng& rng, double scale) {
    ArmNoise n;
    n.x = Wobble::make(rng, 0.5 * scale, 0.15, 0.8);
    n.y = Wobble::make(rng, 0.5 * scale, 0.15, 0.8);
    n.z = Wobble::make(rng, 0.5 * scale, 0.15, 0.8);
    n.twist = Wobble::make(rng, 0.04 * scale, 0.15, 0.6);
    n.flex = Wobble::make(rng, 0.03 * scale, 0.15, 0.6);
    for (Wobble& w : n.curl) w = Wobble::make(rng, 0.025 * scale, 0.2, 0.8);
    n.spread = Wobble::make(rng, 0.015 * scale, 0.2, 0.8);
    return n;
  }
  ArmPose apply(ArmPose p, double t) const {
    p.wrist += Vector3d(x.at(t), y.at(t), z.at(t));
    p.twist += twist.at(t);
    p.flex += flex.at(t);
    for (int f = 0; f < kFingers; ++f)
      p.hand.curl[f] = std::clamp(p.hand.curl[f] + curl[f].at(t), -0.05, 1.05);
    p.hand.spread += spread.at(t);
    return p;
  }
};

struct BodyNoise {
  Wobble hips_x, hips_y, hips_z, yaw, spine_pitch, spine_roll, head_pitch, head_yaw;

  static BodyNoise make(Rng& rng, double scale) {
    BodyNoise n;
    n.hips_x = Wobble::make(rng, 1.0 * scale, 0.1, 0.4);
    n.hips_y = Wobble::make(rng, 0.3 * scale, 0.1, 0.4);
    n.hips_z = Wobble::make(rng, 0.6 * scale, 0.1, 0.4);
    n.yaw = Wobble::make(rng, radians(2) * scale, 0.05, 0.3);
    n.spine_pitch = Wobble::make(rng, radians(1.5) * scale, 0.1, 0.5);
    n.spine_roll = Wobble::make(rng, radians(1.0) * scale, 0.1, 0.5);
    n.head_pitch = Wobble::make(rng, radians(3) * scale, 0.2, 0.8);
    n.head_yaw = Wobble::make(rng, radians(4) * scale, 0.1, 0.5);
    return n;
  }
};

std::vector<Key> arm_keys(const GestureKeys& g, const TakeParams& p, const ArmPose& rest, Rng& rng,
                          std::array<double, 6>* boundaries) {
  std::vector<Key> keys;
  double t = 0;
  keys.push_back({t, rest});
  t += p.rest0;
  (*boundaries)[0] = t;
  keys.push_back({t, rest});
  t += p.preparation;
  (*boundaries)[1] = t;
  keys.push_back({t, g.preparation});
  for (const ArmPose& stroke : g.strokes) {
    t += p.beat;
    keys.push_back({t, stroke});
  }
  (*boundaries)[2] = t;
  ArmPose held = g.strokes.back();
  held.wrist += Vector3d(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
  t += p.hold;
  (*boundaries)[3] = t;
  keys.push_back({t, held});
  t += p.retraction;
  (*boundaries)[4] = t;
  keys.push_back({t, rest});
  t += p.rest1;
  (*boundaries)[5] = t;
  keys.push_back({t, rest});
  return keys;
}

TakeParams take_params(const GestureStyle& style, Rng& rng) {
  TakeParams p;
  p.amplitude = rng.uniform(0.75, 1.25);
  p.speed = rng.uniform(0.8, 1.25);
  p.offset = Vector3d(rng.uniform(-3, 3), rng.uniform(-5, 5), rng.uniform(-3, 3));
  p.repetitions = rng.between(style.min_reps, style.max_reps);
  p.rest0 = rng.uniform(0.4, 0.9);
  p.preparation = rng.uniform(0.4, 0.6) / p.speed;
  p.beat = style.beat * rng.uniform(0.9, 1.1) / p.speed;
  p.hold = rng.uniform(0.25, 0.6);
  p.retraction = rng.uniform(0.5, 0.7) / p.speed;
  p.rest1 = rng.uniform(0.4, 0.8);
  return p;
}

int stroke_keys(int gesture, const TakeParams& p) {
  switch (gesture) {
    case 0:
    case 3:
    case 5:
    case 6:
      return 2 * p.repetitions;
    case 7:
      return 2 * p.repetitions - 1;
    default:
      return 1;
  }
}

// Keeps every take within [3, 6] s: longer rests for short takes, faster phases for long ones.
void fit_duration(int gesture, TakeParams* p) {
  constexpr double kMin = 3.0, kMax = 6.0;
  const double total = p->rest0 + p->preparation + stroke_keys(gesture, *p) * p->beat + p->hold +
                       p->retraction + p->rest1;
  if (total < kMin) {
    p->rest0 += 0.5 * (kMin - total);
    p->rest1 += 0.5 * (kMin - total);
  } else if (total > kMax) {
    const double s = kMax / total;
    for (double* d : {&p->rest0, &p->preparation, &p->beat, &p->hold, &p->retraction, &p->rest1}) {
      *d *= s;
    }
  }
}

void set_rotation(const Joint& joint, const Quaterniond& q, Vector3d* previous, double* row) {
  const Vector3d angles = zyx_near(q, *previous);
  *previous = angles;
  const int c = joint.first_channel + static_cast<int>(joint.channels.size()) - 3;
  row[c] = angles[0];
  row[c + 1] = angles[1];
  row[c + 2] = angles[2];
}

GeneratedTake make_take(const GeneratorOptions& options, int gesture, int variation) {
  const GestureStyle& style = styles()[gesture];
  Rng rng((static_cast<std::uint64_t>(options.seed) << 32) ^
          (static_cast<std::uint64_t>(gesture) << 20) ^ static_cast<std::uint64_t>(variation));
  rng.next();

  GeneratedTake take;
  take.gesture = style.name;
  take.variation = variation;
  take.name = take.gesture + "_v" + std::to_string(variation);

  TakeParams params = take_params(style, rng);
  fit_duration(gesture, &params);
  const bool both = rng.chance(style.two_handed);
  const bool right = rng.chance(0.6);
  take.hands = both ? "both" : (right ? "right" : "left");

  const double heading = options.random_placement ? rng.uniform(-radians(30), radians(30)) : 0;
  const Vector3d origin = options.random_placement
                              ? Vector3d(rng.uniform(-50, 50), 0, rng.uniform(-50, 50))
                              : Vector3d::Zero();
  const BodyNoise body_noise = BodyNoise::make(rng, options.noise);

  std::array<std::vector<Key>, 2> keys;
  std::array<ArmNoise, 2> arm_noise;
  std::array<double, 2> lag = {0, 0};
  std::array<double, 6> boundaries{};
  for (int side : {kRight, kLeft}) {
    Rng arm_rng = rng.fork();
    arm_noise[side] = ArmNoise::make(arm_rng, options.noise);
    const bool active = both || (side == kRight) == right;
    const ArmPose rest = rest_pose_of(jittered(relaxed_hand(), arm_rng));
    std::array<double, 6> b{};
    if (active) {
      const GestureKeys g = gesture_keys(gesture, params, arm_rng);
      keys[side] = arm_keys(g, params, rest, arm_rng, &b);
      if (both && side == kLeft) lag[side] = arm_rng.uniform(0.0, 0.06);
    } else {
      ArmPose idle = rest;
      idle.wrist +=
          Vector3d(arm_rng.uniform(-2, 2), arm_rng.uniform(-1, 1), arm_rng.uniform(-2, 2));
      keys[side] = {{0.0, idle}};
    }
    if (active && (side == kRight || !both)) boundaries = b;
  }

  const Body body = build_body();
  Motion& motion = take.motion;
  motion.skeleton = body.skeleton;
  motion.frame_time = 1.0 / options.fps;
  const double duration = boundaries[5];
  const int frames = static_cast<int>(std::lround(duration * options.fps));
  motion.channels.setZero(frames, motion.skeleton.num_channels());
  std::vector<Vector3d> previous(motion.skeleton.joints.size(), Vector3d::Zero());
  const std::vector<Joint>& joints = motion.skeleton.joints;

  for (int f = 0; f < frames; ++f) {
    const double t = f * motion.frame_time;
    double* row = motion.channels.row(f).data();
    const BodyNoise& n = body_noise;
    const Quaterniond yaw = axis_angle(heading + n.yaw.at(t), Vector3d::UnitY());
    const Vector3d hips(n.hips_x.at(t), kHipsHeight + n.hips_y.at(t), n.hips_z.at(t));
    const Vector3d root = origin + yaw * hips;
    row[0] = root.x();
    row[1] = root.y();
    row[2] = root.z();
    set_rotation(joints[body.hips], yaw, &previous[body.hips], row);
    const Quaterniond sway = axis_angle(n.spine_pitch.at(t) / 3, Vector3d::UnitX()) *
                             axis_angle(n.spine_roll.at(t) / 3, Vector3d::UnitZ());
    for (int j : {body.spine, body.spine1, body.spine2}) {
      set_rotation(joints[j], sway, &previous[j], row);
    }
    const Quaterniond nod = axis_angle(n.head_yaw.at(t) / 2, Vector3d::UnitY()) *
                            axis_angle(n.head_pitch.at(t) / 2, Vector3d::UnitX());
    for (int j : {body.neck, body.head}) set_rotation(joints[j], nod, &previous[j], row);

    for (int side : {kLeft, kRight}) {
      const ArmPose pose = arm_noise[side].apply(evaluate(keys[side], t - lag[side]), t);
      const ArmRotations r = solve_arm(pose);
      auto put = [&](int j, const Quaterniond& q) {
        set_rotation(joints[j], side == kLeft ? mirror(q) : q, &previous[j], row);
      };
      const ArmJoints& arm = body.arms[side];
      put(arm.clavicle, r.clavicle);
      put(arm.upper, r.upper);
      put(arm.fore, r.fore);
      put(arm.hand, r.hand);
      for (int fi = 0; fi < kFingers; ++fi) {
        for (int k = 0; k < 3; ++k) put(arm.fingers[fi][k], r.fingers[fi][k]);
      }
      // Standing with soft knees; the sway of the hips is taken up in the legs.
      const double knee = radians(4) + 0.5 * n.hips_y.at(t) * radians(1);
      put(body.upleg[side], axis_angle(-knee, Vector3d::UnitX()));
      put(body.leg[side], axis_angle(2 * knee, Vector3d::UnitX()));
      put(body.foot[side], axis_angle(-knee, Vector3d::UnitX()));
      put(body.toe[side], Quaterniond::Identity());
    }
  }

  const char* const names[5] = {"rest", "preparation", "stroke", "hold", "retraction"};
  int first = 0;
  for (int i = 0; i < 6 && first < frames; ++i) {
    const int next = i == 5 ? frames
                            : std::clamp(static_cast<int>(std::lround(boundaries[i] * options.fps)),
                                         first + 1, frames);
    take.phases.push_back({names[i == 5 ? 0 : i], first, next - 1});
    first = next;
  }
  return take;
}

}  // namespace

const std::vector<std::string>& gesture_types() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const GestureStyle& s : styles()) out.push_back(s.name);
    return out;
  }();
  return names;
}

Skeleton gesture_skeleton() { return build_body().skeleton; }

Status validate_generator_options(const GeneratorOptions& options) {
  auto bad = [](const std::string& what) {
    return Error(ErrorCode::kInvalidInput, "generator options", what);
  };
  if (options.variations < 1 || options.variations > 1000) {
    return bad("variations must be in 1..1000, not " + std::to_string(options.variations));
  }
  if (!(options.fps >= 10 && options.fps <= 1000)) {
    return bad("fps must be in 10..1000, not " + std::to_string(options.fps));
  }
  if (!(options.noise >= 0 && options.noise <= 5)) {
    return bad("noise must be in 0..5, not " + std::to_string(options.noise));
  }
  return {};
}

Result<GeneratedTake> generate_take(const GeneratorOptions& options, int gesture, int variation) {
  MOTIONDB_TRY_STATUS(validate_generator_options(options));
  const int types = static_cast<int>(styles().size());
  if (gesture < 0 || gesture >= types) {
    return Error(
        ErrorCode::kInvalidInput, "generator",
        "gesture index " + std::to_string(gesture) + " is not in 0.." + std::to_string(types - 1));
  }
  if (variation < 1 || variation > 1000) {
    return Error(ErrorCode::kInvalidInput, "generator",
                 "variation " + std::to_string(variation) + " is not in 1..1000");
  }
  return make_take(options, gesture, variation);
}

std::vector<GeneratedTake> generate_gesture_set(const GeneratorOptions& options) {
  std::vector<GeneratedTake> takes;
  if (!validate_generator_options(options).ok()) return takes;
  for (int g = 0; g < static_cast<int>(styles().size()); ++g) {
    for (int v = 1; v <= options.variations; ++v) takes.push_back(make_take(options, g, v));
  }
  return takes;
}

Status write_gesture_set(const GeneratorOptions& options, const std::filesystem::path& dir) {
  MOTIONDB_TRY_STATUS(validate_generator_options(options));
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return Error(ErrorCode::kIoError, dir.string(), "cannot create directory: " + ec.message());
  }
  std::ostringstream labels, phases;
  labels << "# motiondb default gesture set: seed " << options.seed << ", " << options.variations
         << " variations, " << options.fps << " fps\nfile,gesture\n";
  phases << "file,hands,phase,first_frame,last_frame\n";
  for (int g = 0; g < static_cast<int>(styles().size()); ++g) {
    for (int v = 1; v <= options.variations; ++v) {
      const GeneratedTake take = make_take(options, g, v);
      const std::string file = take.name + ".bvh";
      MOTIONDB_TRY_STATUS(save_bvh(take.motion, dir / file));
      labels << file << ',' << take.gesture << '\n';
      for (const GeneratedPhase& p : take.phases) {
        phases << file << ',' << take.hands << ',' << p.name << ',' << p.first_frame << ','
               << p.last_frame << '\n';
      }
    }
  }
  MOTIONDB_TRY_STATUS(write_file_atomically(dir / "phases.csv", phases.str()));
  return write_file_atomically(dir / "labels.csv", labels.str());
}

}  // namespace motiondb
