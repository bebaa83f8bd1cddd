// Carrying local finger rotations from a source hand to a query hand (doc/synthesis.md).
// Rotations are carried between skeletons by one rotation per hand pair (HandMap), found from
// the rest geometry of the two arms. In this library's Motion model every joint's rest
// orientation is the identity (joint_rotation of zero channels is the identity, ASF axis or
// not), so comparing rest world orientations alone would always give the identity; what differs
// between skeletons is where the bones point at rest (T-pose vs A-pose, facing +Z vs -Z), and
// that is what the alignment compensates. The rest orientations still enter the formula so the
// code stays right if the model ever grows rest rotations. A rest pose with every bone on one
// axis (Bandai's) says nothing about the twist about the forearm; then the quarter turn is taken
// from how the two takes hold their hands where they hang lowest, the most alike posture.
#include <algorithm>
#include <cmath>
#include <limits>

#include "synthesis_internal.h"

namespace motiondb::synthesis_internal {

namespace {

// Below this sine of the angle between the body's up (root -> shoulder) and the forearm at rest,
// up does not fix the twist of the arm frame (see arm_frame).
constexpr double kMinUpSine = 0.2;

// Root-relative orientation and height of one joint in every frame: kinematics.h's
// root_relative(forward_kinematics()), restricted to the joint's chain from the root (a tenth of
// the joints of a full skeleton, so the statistics below stay cheap).
struct JointTrack {
  std::vector<Eigen::Quaterniond> orientation;
  std::vector<double> height;
};

JointTrack root_relative_track(const Motion& motion, int joint) {
  std::vector<int> chain;
  for (int j = joint; j >= 0; j = motion.skeleton.joints[j].parent) chain.push_back(j);
  std::reverse(chain.begin(), chain.end());
  JointTrack track;
  for (int f = 0; f < motion.num_frames(); ++f) {
    const double* row = motion.channels.row(f).data();
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
    Eigen::Quaterniond root = Eigen::Quaterniond::Identity();
    for (size_t k = 0; k < chain.size(); ++k) {
      const Joint& j = motion.skeleton.joints[chain[k]];
      position =
          k == 0 ? joint_translation(j, row) : position + orientation * joint_translation(j, row);
      orientation = (orientation * joint_rotation(j, row)).normalized();
      if (k == 0) root = orientation;
    }
    const Eigen::Quaterniond unturn(
        Eigen::AngleAxisd(-root_heading(root), Eigen::Vector3d::UnitY()));
    track.orientation.push_back((unturn * orientation).normalized());
    track.height.push_back(position.y());  // a turn about +Y keeps the height
  }
  return track;
}

constexpr double kRestFraction = 0.2;

Eigen::Vector3d sagittal_normal(const PoseTrack& rest, const HandRig& rig) {
  const int left = rig.arm(Side::kLeft).shoulder;
  const int right = rig.arm(Side::kRight).shoulder;
  if (left >= 0 && right >= 0) {
    const Eigen::Vector3d across = rest.position(0, right) - rest.position(0, left);
    if (across.norm() > 0) return across.normalized();
  }
  return Eigen::Vector3d::UnitX();
}

// Right-handed orthonormal frame of one arm at rest, in world coordinates after `reflect`:
// e1 along the forearm (elbow -> wrist), e2 the body's up (root -> shoulder) made orthogonal to
// e1, e3 = e1 x e2. When up is nearly parallel to the forearm (a rest pose with every bone on one
// axis, like Bandai's) e2 falls back to the across-the-shoulders axis, then world Y, then Z, and
// `from_up` is false: the twist about e1 is then not known from the rest pose. Empty if the rig
// lacks the joints or the forearm has no length.
struct ArmFrame {
  Eigen::Matrix3d axes;
  bool from_up = true;
};

std::optional<ArmFrame> arm_frame(const PoseTrack& rest, const HandRig& rig, Side side,
                                  const Eigen::Matrix3d& reflect) {
  const ArmRig& arm = rig.arm(side);
  if (arm.shoulder < 0 || arm.elbow < 0 || arm.wrist < 0) return std::nullopt;
  const Eigen::Vector3d forearm =
      reflect * (rest.position(0, arm.wrist) - rest.position(0, arm.elbow));
  if (!(forearm.norm() > 0)) return std::nullopt;
  const Eigen::Vector3d e1 = forearm.normalized();
  std::vector<Eigen::Vector3d> secondary = {
      reflect * (rest.position(0, arm.shoulder) - rest.position(0, rig.root))};
  const int other_shoulder = rig.arm(other(side)).shoulder;
  if (other_shoulder >= 0) {
    secondary.push_back(reflect *
                        (rest.position(0, arm.shoulder) - rest.position(0, other_shoulder)));
  }
  secondary.push_back(Eigen::Vector3d::UnitY());
  secondary.push_back(Eigen::Vector3d::UnitZ());
  for (size_t i = 0; i < secondary.size(); ++i) {
    const Eigen::Vector3d& up = secondary[i];
    const Eigen::Vector3d orthogonal = up - up.dot(e1) * e1;
    if (up.norm() > 0 && orthogonal.norm() > kMinUpSine * up.norm()) {
      ArmFrame frame;
      frame.axes.col(0) = e1;
      frame.axes.col(1) = orthogonal.normalized();
      frame.axes.col(2) = e1.cross(frame.axes.col(1));
      frame.from_up = i == 0;
      return frame;
    }
  }
  return std::nullopt;
}

double forearm_length(const PoseTrack& rest, const ArmRig& arm) {
  if (arm.elbow < 0 || arm.wrist < 0) return 0;
  return (rest.position(0, arm.wrist) - rest.position(0, arm.elbow)).norm();
}

}  // namespace

Eigen::Quaterniond mean_lowest_orientation(const Motion& motion, int joint) {
  if (joint < 0 || motion.num_frames() == 0) return Eigen::Quaterniond::Identity();
  const JointTrack track = root_relative_track(motion, joint);
  std::vector<int> frames(track.height.size());
  for (size_t f = 0; f < frames.size(); ++f) frames[f] = static_cast<int>(f);
  const size_t keep =
      std::max<size_t>(1, static_cast<size_t>(kRestFraction * static_cast<double>(frames.size())));
  std::stable_sort(frames.begin(), frames.end(),
                   [&](int a, int b) { return track.height[a] < track.height[b]; });
  std::vector<Eigen::Quaterniond> lowest;
  for (size_t i = 0; i < keep; ++i) lowest.push_back(track.orientation[frames[i]]);
  return mean_rotation(lowest);
}

// The alignment of doc/synthesis.md: world = F_query * F_source^T maps the source arm's rest frame
// onto the query's; the wrists' rest orientations (identity in this model) turn it into wrist-local
// terms. If either rest pose leaves the twist about the forearm open, the quarter turn about the
// query's forearm that best matches the takes' mean root-relative wrist orientations is added.
HandMap make_hand_map(TakeContext* source, Side source_side, TakeContext* query, Side query_side) {
  HandMap map;
  map.mirror = source_side != query_side;
  const Eigen::Vector3d normal_world = sagittal_normal(source->rest, *source->rig);
  const Eigen::Matrix3d reflect =
      map.mirror ? Eigen::Matrix3d(Eigen::Matrix3d::Identity() -
                                   2.0 * normal_world * normal_world.transpose())
                 : Eigen::Matrix3d::Identity();
  const std::optional<ArmFrame> source_frame =
      arm_frame(source->rest, *source->rig, source_side, reflect);
  const std::optional<ArmFrame> query_frame =
      arm_frame(query->rest, *query->rig, query_side, Eigen::Matrix3d::Identity());
  Eigen::Matrix3d world = Eigen::Matrix3d::Identity();
  if (source_frame && query_frame) world = query_frame->axes * source_frame->axes.transpose();

  const int source_wrist = source->rig->arm(source_side).wrist;
  const int query_wrist = query->rig->arm(query_side).wrist;
  const Eigen::Matrix3d source_rest_orientation =
      source_wrist >= 0 ? source->rest.orientation(0, source_wrist).toRotationMatrix()
                        : Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d query_rest_orientation =
      query_wrist >= 0 ? query->rest.orientation(0, query_wrist).toRotationMatrix()
                       : Eigen::Matrix3d::Identity();
  auto local_align = [&](const Eigen::Matrix3d& w) {
    return Eigen::Matrix3d(query_rest_orientation.transpose() * w * source_rest_orientation);
  };

  if (source_frame && query_frame && !(source_frame->from_up && query_frame->from_up) &&
      source_wrist >= 0 && query_wrist >= 0) {
    // Physically equal hand poses satisfy W_source = W_query * align (W: root-relative wrist
    // orientations), so compare the takes' means. Only the twist of the mismatch about the hand
    // axis counts: the two takes hold their forearms differently, and that swing says nothing
    // about which way the palm faces. Mirrored, the source's mean is reflected through the
    // root-relative sagittal plane (x = 0) and its local frame through the rest one.
    Eigen::Matrix3d source_mean = source->mean_wrist(source_side).toRotationMatrix();
    if (map.mirror) {
      const Eigen::Matrix3d across = Eigen::Vector3d(-1, 1, 1).asDiagonal();
      source_mean = across * source_mean * source_rest_orientation.transpose() * reflect *
                    source_rest_orientation;
    }
    const Eigen::Matrix3d query_mean = query->mean_wrist(query_side).toRotationMatrix();
    const Eigen::Vector3d axis = query_frame->axes.col(0);
    const Eigen::Vector3d source_axis =
        source_rest_orientation.transpose() * source_frame->axes.col(0);
    double best = std::numeric_limits<double>::infinity();
    Eigen::Matrix3d best_world = world;
    for (int quarter = 0; quarter < 4; ++quarter) {
      const Eigen::Matrix3d turned =
          Eigen::AngleAxisd(quarter * M_PI / 2, axis).toRotationMatrix() * world;
      const Eigen::Quaterniond mismatch(
          Eigen::Matrix3d((query_mean * local_align(turned)).transpose() * source_mean));
      const double twist =
          std::abs(2.0 * std::atan2(mismatch.vec().dot(source_axis), mismatch.w()));
      const double error = std::min(twist, 2 * M_PI - twist);
      if (error < best) {
        best = error;
        best_world = turned;
      }
    }
    world = best_world;
  }

  map.align = Eigen::Quaterniond(local_align(world)).normalized();
  map.normal = source_rest_orientation.transpose() * normal_world;
  map.linear = query_rest_orientation.transpose() * world * reflect;
  const double source_length = forearm_length(source->rest, source->rig->arm(source_side));
  const double query_length = forearm_length(query->rest, query->rig->arm(query_side));
  if (source_length > 0 && query_length > 0) map.scale = query_length / source_length;
  return map;
}

const HandMap& HandMaps::get(std::int64_t take_id, TakeContext* take, Side source_side,
                             Side query_side) {
  std::unique_ptr<HandMap>& map =
      maps_[std::make_tuple(take_id, static_cast<int>(source_side), static_cast<int>(query_side))];
  if (!map) map = std::make_unique<HandMap>(make_hand_map(take, source_side, &query_, query_side));
  return *map;
}

}  // namespace motiondb::synthesis_internal
