// Rest-pose-aware retargeting of finger rotations (issue 13; doc/synthesis.md, "Rest-pose
// correction"). In this library's Motion model every joint's rest orientation is the identity, so
// what differs between two rigs' hands at rest is where their finger bones point (the OFFSETs):
// one rig's rest hand may be flat, another's relaxed, the thumbs at different angles. Carrying a
// local rotation unchanged then gives a different physical finger pose. Per paired joint j a
// constant rotation C_j (query wrist frame) turns the query's rest bone onto the source's, carried
// into the query wrist frame by T (the hand alignment, mirrored or not), and a carried local
// rotation becomes
//
//   L_query(j) = E_parent^-1 * carried(L_source(j)) * C_j,   carried(L) = T L T^-1,
//
// which makes the query's wrist-relative joint orientation T G_source(j) T^-1 C_j: every query bone
// points where the aligned source bone points, whatever the two rest poses. E_parent is the
// correction of the query joint's parent (the identity for the wrist; an unpaired joint, which
// stays at rest, passes its parent's on).
#ifndef MOTIONDB_REST_CORRECTION_H_
#define MOTIONDB_REST_CORRECTION_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "motiondb/finger_retarget.h"
#include "motiondb/hand_rig.h"
#include "motiondb/motion.h"

namespace motiondb {

// Where finger joint `joint` of `arm` points at rest, in the wrist's frame (rest orientations are
// the identity, so in the skeleton's frame too): the offset of the next joint of its finger chain,
// else of its first child (an End Site), unnormalized. Zero when it has neither or that bone has
// no length (ZEGGS's zero-length tips).
Eigen::Vector3d rest_bone(const Skeleton& skeleton, const ArmRig& arm, int joint);

// The smallest rotation taking direction `from` onto direction `to` (lengths do not matter).
// Exactly the identity when they are parallel within 1e-9 (sine of the angle). Empty when either
// has no length or they are antiparallel within the same bound: then no rotation is the smallest.
std::optional<Eigen::Quaterniond> minimal_rotation(const Eigen::Vector3d& from,
                                                   const Eigen::Vector3d& to);

// One paired query joint's constant corrections (the formula above).
struct RestCorrection {
  Eigen::Quaterniond joint = Eigen::Quaterniond::Identity();   // C_j
  Eigen::Quaterniond parent = Eigen::Quaterniond::Identity();  // E_parent
  bool identity = true;  // both exactly the identity: apply() returns its argument bit for bit

  // E_parent^-1 * carried * C_j: `carried` is the source's local rotation already carried into the
  // query wrist frame (T L T^-1).
  Eigen::Quaterniond apply(const Eigen::Quaterniond& carried) const;
};

// Whether two skeletons have the same rest geometry: the same parents, offsets and axes joint by
// joint (names and channels aside). Then no correction is needed, mirrored or not.
bool same_rest_geometry(const Skeleton& a, const Skeleton& b);

// One correction per pair (in `pairs` order, as retarget_finger_joints gives them for these arms).
// source_to_query (T) maps a vector in the source wrist frame into the query wrist frame: a
// rotation, or a rotation times a reflection for hands of different sides. All identity when the
// skeletons have the same rest geometry (same_rest_geometry). A query joint without a partner
// (stays at rest) and a bone with no direction on either side (no child, zero length) or pointing
// against the aligned source's (antiparallel) get their parent's correction: C_j = E_parent, i.e.
// the rotation is carried in the parent bone's corrected frame.
std::vector<RestCorrection> rest_corrections(const Skeleton& query, const ArmRig& query_arm,
                                             const Skeleton& source, const ArmRig& source_arm,
                                             const std::vector<FingerJointPair>& pairs,
                                             const Eigen::Matrix3d& source_to_query);

// Angle in degrees between the query's rest bone of each pair and its partner's, the latter carried
// by source_to_query; negative when either has no direction or the joint has no partner. What
// rest_corrections corrects, for reports and docs.
std::vector<double> rest_bone_angles(const Skeleton& query, const ArmRig& query_arm,
                                     const Skeleton& source, const ArmRig& source_arm,
                                     const std::vector<FingerJointPair>& pairs,
                                     const Eigen::Matrix3d& source_to_query);

}  // namespace motiondb

#endif  // MOTIONDB_REST_CORRECTION_H_
