// Rest-pose-aware retargeting of finger rotations (rest_correction.h; doc/synthesis.md,
// "Rest-pose correction").
#include "motiondb/rest_correction.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace motiondb {

namespace {

// Sine of the angle below which two directions count as parallel (or antiparallel).
constexpr double kParallelSine = 1e-9;

bool exactly_identity(const Eigen::Quaterniond& q) {
  return q.w() == 1.0 && q.x() == 0.0 && q.y() == 0.0 && q.z() == 0.0;
}

}  // namespace

Eigen::Vector3d rest_bone(const Skeleton& skeleton, const ArmRig& arm, int joint) {
  if (joint < 0 || joint >= skeleton.num_joints()) return Eigen::Vector3d::Zero();
  int child = -1;
  for (const std::vector<int>& chain : arm.fingers) {
    const auto at = std::find(chain.begin(), chain.end(), joint);
    if (at != chain.end() && at + 1 != chain.end()) child = *(at + 1);
  }
  if (child < 0) {
    const std::vector<int> children = skeleton.children(joint);
    if (!children.empty()) child = children.front();
  }
  return child < 0 ? Eigen::Vector3d::Zero() : skeleton.joints[child].offset;
}

std::optional<Eigen::Quaterniond> minimal_rotation(const Eigen::Vector3d& from,
                                                   const Eigen::Vector3d& to) {
  if (!(from.norm() > 0) || !(to.norm() > 0)) return std::nullopt;
  const Eigen::Vector3d a = from.normalized();
  const Eigen::Vector3d b = to.normalized();
  const Eigen::Vector3d cross = a.cross(b);
  const double sine = cross.norm();
  const double cosine = a.dot(b);
  if (sine < kParallelSine) {
    if (cosine > 0) return Eigen::Quaterniond::Identity();
    return std::nullopt;
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(std::atan2(sine, cosine), cross / sine));
}

Eigen::Quaterniond RestCorrection::apply(const Eigen::Quaterniond& carried) const {
  if (identity) return carried;
  return (parent.conjugate() * carried * joint).normalized();
}

bool same_rest_geometry(const Skeleton& a, const Skeleton& b) {
  if (a.num_joints() != b.num_joints()) return false;
  for (int j = 0; j < a.num_joints(); ++j) {
    const Joint& x = a.joints[j];
    const Joint& y = b.joints[j];
    if (x.parent != y.parent || x.offset != y.offset || x.axis.coeffs() != y.axis.coeffs()) {
      return false;
    }
  }
  return true;
}

std::vector<RestCorrection> rest_corrections(const Skeleton& query, const ArmRig& query_arm,
                                             const Skeleton& source, const ArmRig& source_arm,
                                             const std::vector<FingerJointPair>& pairs,
                                             const Eigen::Matrix3d& source_to_query) {
  std::vector<RestCorrection> out(pairs.size());
  if (same_rest_geometry(query, source)) return out;
  // The correction each query finger joint hands on to its children (E); the wrist's and any
  // joint's outside the fingers is the identity. Pairs run from the hand outwards, so a parent
  // comes before its children.
  std::map<int, Eigen::Quaterniond> handed_on;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const int joint = pairs[k].query_joint;
    const int parent = joint >= 0 ? query.joints[joint].parent : -1;
    const auto found = handed_on.find(parent);
    RestCorrection& c = out[k];
    c.parent = found == handed_on.end() ? Eigen::Quaterniond::Identity() : found->second;
    c.joint = c.parent;
    if (pairs[k].source_joint >= 0) {
      const std::optional<Eigen::Quaterniond> turn =
          minimal_rotation(rest_bone(query, query_arm, joint),
                           source_to_query * rest_bone(source, source_arm, pairs[k].source_joint));
      if (turn) c.joint = *turn;
    }
    c.identity = exactly_identity(c.joint) && exactly_identity(c.parent);
    handed_on[joint] = c.joint;
  }
  return out;
}

std::vector<double> rest_bone_angles(const Skeleton& query, const ArmRig& query_arm,
                                     const Skeleton& source, const ArmRig& source_arm,
                                     const std::vector<FingerJointPair>& pairs,
                                     const Eigen::Matrix3d& source_to_query) {
  std::vector<double> out;
  for (const FingerJointPair& pair : pairs) {
    const Eigen::Vector3d a = rest_bone(query, query_arm, pair.query_joint);
    const Eigen::Vector3d b =
        pair.source_joint >= 0
            ? Eigen::Vector3d(source_to_query * rest_bone(source, source_arm, pair.source_joint))
            : Eigen::Vector3d::Zero();
    if (!(a.norm() > 0) || !(b.norm() > 0)) {
      out.push_back(-1.0);
      continue;
    }
    out.push_back(std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI);
  }
  return out;
}

}  // namespace motiondb
