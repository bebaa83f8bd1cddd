// The default gesture set's skeleton and its arm IK (generator_internal.h): a BVH-style body
// with full finger chains on both hands, and the joint rotations that reach an arm pose keyed in
// right-arm space: clavicle shrug, a two-bone IK with the elbow towards a pole and a swivel,
// forearm twist measured from "thumb up", wrist flexion and deviation, finger curl and spread, and
// the thumb drawn to the index or middle tip by opposition.
#include <algorithm>
#include <cmath>
#include <string>

#include "generator_internal.h"

namespace motiondb::generator_internal {

namespace {

const char* const kFingerNames[kFingers] = {"Thumb", "Index", "Middle", "Ring", "Pinky"};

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

}  // namespace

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

Quaterniond axis_angle(double angle, const Vector3d& axis) {
  return Quaterniond(AngleAxisd(angle, axis.normalized()));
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

}  // namespace motiondb::generator_internal
