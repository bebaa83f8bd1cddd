// Finger synthesis (doc/synthesis.md). Per hand: a Viterbi pass over the ranked candidates picks
// one per query segment; each chosen source segment is sampled through a linear time warp with
// slerp between source frames; neighbouring segments are cross-faded around their seam; the local
// rotations are written back as the joints' Euler channels.
//
// Why the pieces look the way they do:
// - Sampling works on the source take, not on a copy of the segment, so a warp can run past the
//   segment's ends. That is what the blend uses: around a seam both neighbours are evaluated on
//   the same query frames (the previous one continuing into the next segment's frames, the next
//   one starting early), so the cross-fade mixes two real motions instead of holding a pose.
// - Rotations are carried between skeletons by one rotation per hand pair (HandMap), found from
//   the rest geometry of the two arms. In this library's Motion model every joint's rest
//   orientation is the identity (joint_rotation of zero channels is the identity, ASF axis or
//   not), so comparing rest world orientations alone would always give the identity; what differs
//   between skeletons is where the bones point at rest (T-pose vs A-pose, facing +Z vs -Z), and
//   that is what the alignment compensates. The rest orientations still enter the formula so the
//   code stays right if the model ever grows rest rotations. A rest pose with every bone on one
//   axis (Bandai's) says nothing about the twist about the forearm; then the quarter turn is taken
//   from how the two takes hold their hands where they hang lowest, the most alike posture.
#include "motiondb/synthesis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <utility>

#include "motiondb/finger_retarget.h"
#include "motiondb/kinematics.h"

namespace motiondb {

namespace {

constexpr const char* kWhere = "synthesize_fingers";

// Below this sine of the angle between the body's up (root -> shoulder) and the forearm at rest,
// up does not fix the twist of the arm frame (see arm_frame).
constexpr double kMinUpSine = 0.2;

Error invalid(const std::string& where, const std::string& what) {
  return Error(ErrorCode::kInvalidInput, where, what);
}

std::string segment_where(Side side, size_t segment) {
  return std::string(kWhere) + ": " + side_name(side) + " hand, query segment " +
         std::to_string(segment);
}

std::string candidate_where(Side side, size_t segment, size_t candidate) {
  return segment_where(side, segment) + ", candidate " + std::to_string(candidate);
}

Side other(Side side) { return side == Side::kLeft ? Side::kRight : Side::kLeft; }

// ---------------------------------------------------------------------------------------------
// Input checks (all before any computation).

Status check_options(const SynthesisOptions& options) {
  if (!std::isfinite(options.transition_weight) || options.transition_weight < 0) {
    return invalid(kWhere, "transition_weight must be finite and >= 0, got " +
                               std::to_string(options.transition_weight));
  }
  if (!(options.time_warp >= 0 && options.time_warp <= 1)) {
    return invalid(kWhere, "time_warp must be in [0, 1], got " + std::to_string(options.time_warp));
  }
  if (!std::isfinite(options.blend_seconds) || options.blend_seconds < 0) {
    return invalid(kWhere, "blend_seconds must be finite and >= 0, got " +
                               std::to_string(options.blend_seconds));
  }
  if (!(options.anchor_weight >= 0 && options.anchor_weight <= 1)) {
    return invalid(kWhere, "anchor_weight must be in [0, 1], got " +
                               std::to_string(options.anchor_weight));
  }
  if (!std::isfinite(options.anchor_confidence) || options.anchor_confidence < 0) {
    return invalid(kWhere, "anchor_confidence must be finite and >= 0, got " +
                               std::to_string(options.anchor_confidence));
  }
  if (options.pose_average < 1) {
    return invalid(kWhere,
                   "pose_average must be at least 1, got " + std::to_string(options.pose_average));
  }
  if (!std::isfinite(options.match_speed) || options.match_speed < 0) {
    return invalid(kWhere, "match_speed must be finite and >= 0, got " +
                               std::to_string(options.match_speed));
  }
  if (!(options.motion_gain >= 0 && options.motion_gain <= 4)) {
    return invalid(kWhere, "motion_gain must be in [0, 4], got " +
                               std::to_string(options.motion_gain));
  }
  return {};
}

Status check_motion(const Motion& motion, const std::string& where) {
  MOTIONDB_TRY_STATUS(motion.skeleton.validate(where));
  if (motion.channels.cols() != motion.skeleton.num_channels()) {
    return invalid(where, "channel matrix has " + std::to_string(motion.channels.cols()) +
                              " columns, the skeleton " +
                              std::to_string(motion.skeleton.num_channels()) + " channels");
  }
  if (motion.num_frames() < 1) return invalid(where, "motion has no frames");
  if (!std::isfinite(motion.frame_time) || motion.frame_time <= 0) {
    return invalid(where, "frame time must be positive, got " + std::to_string(motion.frame_time));
  }
  if (!motion.channels.allFinite()) return invalid(where, "motion has non-finite channel values");
  return {};
}

Status check_rig(const HandRig& rig, const Skeleton& skeleton, const std::string& where) {
  const int n = skeleton.num_joints();
  auto bad = [&](int joint) {
    return joint < -1 || joint >= n || (joint >= 0 && skeleton.joints[joint].end_site);
  };
  if (rig.root < 0 || rig.root >= n) {
    return invalid(where, "rig root " + std::to_string(rig.root) + " is not a joint");
  }
  for (int s = 0; s < 2; ++s) {
    const ArmRig& arm = rig.arms[s];
    const std::string side = side_name(static_cast<Side>(s));
    for (int joint : {arm.shoulder, arm.elbow, arm.wrist}) {
      if (bad(joint))
        return invalid(
            where, "rig " + side + " arm names joint " + std::to_string(joint) + ", not a joint");
    }
    for (const std::vector<int>& chain : arm.fingers) {
      for (int joint : chain) {
        if (joint < 0 || bad(joint)) {
          return invalid(where, "rig " + side + " finger chain names joint " +
                                    std::to_string(joint) + ", not a joint");
        }
      }
    }
    if (arm.has_fingers() && arm.wrist < 0) {
      return invalid(where, "rig has " + side + " fingers but no " + side + " wrist");
    }
  }
  return {};
}

Status check_segments(const std::vector<QuerySegmentMatches>& matches, Side side, int num_frames) {
  int previous_last = -1;
  for (size_t i = 0; i < matches.size(); ++i) {
    const Segment& segment = matches[i].segment;
    const std::string where = segment_where(side, i);
    if (segment.hand != side) {
      return invalid(where,
                     std::string("segment belongs to the ") + side_name(segment.hand) + " hand");
    }
    if (segment.first_frame < 0 || segment.last_frame < segment.first_frame ||
        segment.last_frame >= num_frames) {
      return invalid(where, "frames " + std::to_string(segment.first_frame) + ".." +
                                std::to_string(segment.last_frame) +
                                " are not inside the query's " + std::to_string(num_frames) +
                                " frames");
    }
    if (segment.first_frame <= previous_last) {
      return invalid(where, "segment starts at frame " + std::to_string(segment.first_frame) +
                                ", not after the previous segment's last frame " +
                                std::to_string(previous_last));
    }
    previous_last = segment.last_frame;
    if (matches[i].candidates.empty()) return invalid(where, "segment has no candidates");
    for (size_t c = 0; c < matches[i].candidates.size(); ++c) {
      const FingerCandidate& candidate = matches[i].candidates[c];
      if (!std::isfinite(candidate.distance) || candidate.distance < 0) {
        return invalid(candidate_where(side, i, c), "distance must be finite and >= 0, got " +
                                                        std::to_string(candidate.distance));
      }
      if (candidate.first_frame < 0 || candidate.last_frame < candidate.first_frame) {
        return invalid(candidate_where(side, i, c),
                       "bad frame range " + std::to_string(candidate.first_frame) + ".." +
                           std::to_string(candidate.last_frame));
      }
    }
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Takes: the query and the sources (fetched once each).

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

// Mean orientation over the kRestFraction of frames in which the joint is lowest: where the arm
// hangs at the side, the most alike posture of any two takes.
constexpr double kRestFraction = 0.2;

Eigen::Quaterniond mean_lowest_orientation(const Motion& motion, int joint) {
  if (joint < 0 || motion.num_frames() == 0) return Eigen::Quaterniond::Identity();
  const JointTrack track = root_relative_track(motion, joint);
  std::vector<int> frames(track.height.size());
  for (size_t f = 0; f < frames.size(); ++f) frames[f] = static_cast<int>(f);
  const size_t keep = std::max<size_t>(1, static_cast<size_t>(kRestFraction * frames.size()));
  std::stable_sort(frames.begin(), frames.end(),
                   [&](int a, int b) { return track.height[a] < track.height[b]; });
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (size_t i = 0; i < keep; ++i) {
    const Eigen::Vector4d q = track.orientation[frames[i]].coeffs();
    sum += q.dot(sum) < 0 ? Eigen::Vector4d(-q) : q;
  }
  Eigen::Quaterniond mean = Eigen::Quaterniond::Identity();
  if (sum.norm() > 0) mean.coeffs() = sum.normalized();
  return mean;
}

// A take as the hand alignment needs it: motion, rig, rest pose and, computed on first use, the
// mean root-relative orientation of each wrist where it hangs lowest.
struct TakeContext {
  const Motion* motion = nullptr;
  const HandRig* rig = nullptr;
  PoseTrack rest;

  TakeContext(const Motion* m, const HandRig* r)
      : motion(m), rig(r), rest(rest_pose(m->skeleton)) {}

  const Eigen::Quaterniond& mean_wrist(Side side) {
    std::optional<Eigen::Quaterniond>& mean = mean_wrist_[static_cast<int>(side)];
    if (!mean) mean = mean_lowest_orientation(*motion, rig->arm(side).wrist);
    return *mean;
  }

 private:
  std::array<std::optional<Eigen::Quaterniond>, 2> mean_wrist_;
};

class SourceCache {
 public:
  explicit SourceCache(const std::function<Result<FingerSource>(std::int64_t)>& fetch)
      : fetch_(fetch) {}

  Result<TakeContext*> get(std::int64_t take_id, const std::string& where) {
    const auto found = takes_.find(take_id);
    if (found != takes_.end()) return found->second.get();
    if (!fetch_) return Error(ErrorCode::kNotFound, where, "no source callback given");
    MOTIONDB_TRY(const FingerSource source, fetch_(take_id));
    const std::string take_where = where + ", take " + std::to_string(take_id);
    if (source.motion == nullptr || source.rig == nullptr) {
      return invalid(take_where, "source callback returned no motion or rig");
    }
    MOTIONDB_TRY_STATUS(check_motion(*source.motion, take_where));
    MOTIONDB_TRY_STATUS(check_rig(*source.rig, source.motion->skeleton, take_where));
    auto take = std::make_unique<TakeContext>(source.motion, source.rig);
    TakeContext* out = take.get();
    takes_.emplace(take_id, std::move(take));
    return out;
  }

 private:
  const std::function<Result<FingerSource>(std::int64_t)>& fetch_;
  std::map<std::int64_t, std::unique_ptr<TakeContext>> takes_;
};

// ---------------------------------------------------------------------------------------------
// Carrying local finger rotations from a source hand to a query hand.

// Source wrist-local -> query wrist-local. A local rotation L of a source finger joint becomes
// align * mirror(L) * align^-1, where mirror(L) = M L M with M the reflection through the source's
// sagittal plane (only when the two hands are different sides). Offsets (rest vectors in world
// coordinates of the source) become `linear` * v in the query's.
struct HandMap {
  Eigen::Quaterniond align = Eigen::Quaterniond::Identity();
  bool mirror = false;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();  // mirror plane normal, source wrist-local
  Eigen::Matrix3d linear = Eigen::Matrix3d::Identity();
  double scale = 1.0;  // query forearm length / source forearm length (for attached offsets)

  Eigen::Quaterniond apply(const Eigen::Quaterniond& local) const {
    Eigen::Quaterniond q = local;
    if (mirror) {
      const Eigen::Vector3d v = local.vec();
      q.vec() = 2.0 * v.dot(normal) * normal - v;  // M R M for a reflection M = I - 2 n n^T
    }
    return align * q * align.conjugate();
  }
};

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

// ---------------------------------------------------------------------------------------------
// Attaching finger chains to a query side that has none.

struct AttachPlan {
  const TakeContext* source = nullptr;
  Side source_side = Side::kRight;
  const HandMap* map = nullptr;
};

struct Output {
  Motion motion;
  HandRig rig;
};

std::vector<ChannelType> rotation_channels_like(const Joint& joint) {
  std::vector<ChannelType> out;
  for (ChannelType type : joint.channels) {
    if (is_rotation(type)) out.push_back(type);
  }
  if (out.size() == 3) return out;
  return {ChannelType::kZrotation, ChannelType::kYrotation, ChannelType::kXrotation};
}

std::string unique_name(const std::string& wanted, std::set<std::string>* names) {
  const std::string base = wanted.empty() ? std::string("finger") : wanted;
  std::string name = base;
  for (int n = 2; names->count(name) > 0; ++n) name = base + "_" + std::to_string(n);
  names->insert(name);
  return name;
}

// The query skeleton with, under each planned wrist, the source's chains instead of the wrist's
// End Sites, rebuilt depth-first; body channel columns copied bit for bit, new ones zero.
Result<Output> attach_fingers(const Motion& query, const HandRig& query_rig,
                              const std::array<std::optional<AttachPlan>, 2>& plans) {
  const Skeleton& in = query.skeleton;
  const int n = in.num_joints();
  std::vector<std::vector<int>> children(static_cast<size_t>(n));
  for (int j = 1; j < n; ++j) children[in.joints[j].parent].push_back(j);
  std::array<int, 2> wrists = {-1, -1};
  for (int s = 0; s < 2; ++s) {
    if (plans[s]) wrists[s] = query_rig.arms[s].wrist;
  }
  auto planned_side = [&](int joint) {
    for (int s = 0; s < 2; ++s) {
      if (wrists[s] >= 0 && wrists[s] == joint) return s;
    }
    return -1;
  };

  Output out;
  Skeleton& skeleton = out.motion.skeleton;
  skeleton.name = in.name;
  skeleton.metres_per_unit = in.metres_per_unit;
  std::set<std::string> names;
  for (const Joint& joint : in.joints) {
    if (!joint.end_site) names.insert(joint.name);
  }
  std::vector<int> old_to_new(static_cast<size_t>(n), -1);
  std::vector<std::pair<int, int>>
      copied_columns;  // (old first column, new first column) per joint
  std::vector<int> copied_widths;
  std::array<std::array<std::vector<int>, kNumFingers>, 2> new_fingers;
  int column = 0;

  auto emit = [&](Joint joint) {
    joint.first_channel = column;
    column += static_cast<int>(joint.channels.size());
    skeleton.joints.push_back(std::move(joint));
    return skeleton.num_joints() - 1;
  };
  auto emit_chains = [&](int side, int new_wrist) {
    const AttachPlan& plan = *plans[side];
    const Skeleton& source = plan.source->motion->skeleton;
    const PoseTrack& rest = plan.source->rest;
    const ArmRig& source_arm = plan.source->rig->arm(plan.source_side);
    const Eigen::Matrix3d to_query = plan.map->scale * plan.map->linear;
    for (int f = 0; f < kNumFingers; ++f) {
      int parent = new_wrist;
      int previous_source = source_arm.wrist;
      for (int source_joint : source_arm.fingers[f]) {
        Joint joint;
        joint.name = unique_name(source.joints[source_joint].name, &names);
        joint.parent = parent;
        joint.offset =
            to_query * (rest.position(0, source_joint) - rest.position(0, previous_source));
        joint.channels = rotation_channels_like(source.joints[source_joint]);
        parent = emit(std::move(joint));
        new_fingers[side][f].push_back(parent);
        previous_source = source_joint;
      }
      if (source_arm.fingers[f].empty()) continue;
      Joint tip;
      tip.end_site = true;
      tip.parent = parent;
      for (int child : source.children(previous_source)) {
        if (source.joints[child].end_site) {
          tip.offset = to_query * (rest.position(0, child) - rest.position(0, previous_source));
          break;
        }
      }
      emit(std::move(tip));
    }
  };

  struct Open {
    int joint;
    size_t next_child;
  };
  std::vector<Open> stack;
  auto open = [&](int j) {
    Joint joint = in.joints[j];
    joint.parent = joint.parent < 0 ? -1 : old_to_new[joint.parent];
    const int old_column = joint.first_channel;
    const int width = static_cast<int>(joint.channels.size());
    const int index = emit(std::move(joint));
    old_to_new[j] = index;
    if (width > 0) {
      copied_columns.emplace_back(old_column, skeleton.joints[index].first_channel);
      copied_widths.push_back(width);
    }
    stack.push_back({j, 0});
  };
  open(0);
  while (!stack.empty()) {
    Open& top = stack.back();
    const int joint = top.joint;
    if (top.next_child < children[joint].size()) {
      const int child = children[joint][top.next_child++];
      const bool dropped = in.joints[child].end_site && planned_side(joint) >= 0;
      if (!dropped) open(child);
      continue;
    }
    stack.pop_back();
    const int side = planned_side(joint);
    if (side >= 0) emit_chains(side, old_to_new[joint]);
  }

  out.motion.frame_time = query.frame_time;
  out.motion.channels = ChannelMatrix::Zero(query.num_frames(), column);
  for (size_t k = 0; k < copied_columns.size(); ++k) {
    out.motion.channels.middleCols(copied_columns[k].second, copied_widths[k]) =
        query.channels.middleCols(copied_columns[k].first, copied_widths[k]);
  }

  auto remap = [&](int joint) { return joint < 0 ? -1 : old_to_new[joint]; };
  out.rig.root = remap(query_rig.root);
  for (int s = 0; s < 2; ++s) {
    const ArmRig& arm = query_rig.arms[s];
    ArmRig& mapped = out.rig.arms[s];
    mapped.shoulder = remap(arm.shoulder);
    mapped.elbow = remap(arm.elbow);
    mapped.wrist = remap(arm.wrist);
    for (int f = 0; f < kNumFingers; ++f) {
      if (plans[s]) {
        mapped.fingers[f] = new_fingers[s][f];
      } else {
        for (int joint : arm.fingers[f]) mapped.fingers[f].push_back(remap(joint));
      }
    }
  }
  const Status valid = skeleton.validate(std::string(kWhere) + ": attached skeleton");
  if (!valid.ok()) return Error(ErrorCode::kInternal, valid.error().where(), valid.error().what());
  return out;
}

// ---------------------------------------------------------------------------------------------
// Sampling a candidate's finger rotations, in the query's terms.

// One query finger joint: output joint index and its place in the rig.
struct Slot {
  int joint = -1;
  int finger = 0;
  int position = 0;
};

std::vector<Slot> hand_slots(const HandRig& rig, Side side) {
  std::vector<Slot> slots;
  const ArmRig& arm = rig.arm(side);
  for (int f = 0; f < kNumFingers; ++f) {
    for (size_t k = 0; k < arm.fingers[f].size(); ++k) {
      slots.push_back({arm.fingers[f][k], f, static_cast<int>(k)});
    }
  }
  return slots;
}

using Pose = std::vector<Eigen::Quaterniond>;  // one local rotation per slot

class Sampler {
 public:
  // source_joints: per slot, the source joint paired with it (finger_retarget.h), or -1.
  Sampler(const TakeContext& source, std::vector<int> source_joints, const HandMap& map)
      : motion_(source.motion), map_(map), source_joints_(std::move(source_joints)) {}

  int num_frames() const { return motion_->num_frames(); }
  double frame_time() const { return motion_->frame_time; }

  // Rotations at fractional source frame u (clamped to the take): slerp between frames floor(u)
  // and floor(u) + 1, then carried to the query hand. A slot with no source joint is at rest.
  void sample(double u, Pose* pose) const {
    const int last = motion_->num_frames() - 1;
    u = std::clamp(u, 0.0, static_cast<double>(last));
    const int a = std::min(static_cast<int>(std::floor(u)), last);
    const double alpha = a < last ? u - a : 0.0;
    const double* row_a = motion_->channels.row(a).data();
    const double* row_b = alpha > 0 ? motion_->channels.row(a + 1).data() : row_a;
    pose->resize(source_joints_.size());
    for (size_t k = 0; k < source_joints_.size(); ++k) {
      const int j = source_joints_[k];
      if (j < 0) {
        (*pose)[k] = Eigen::Quaterniond::Identity();
        continue;
      }
      const Joint& joint = motion_->skeleton.joints[j];
      Eigen::Quaterniond q = joint_rotation(joint, row_a);
      if (alpha > 0) q = slerp_shortest(q, joint_rotation(joint, row_b), alpha);
      (*pose)[k] = map_.apply(q);
    }
  }

 private:
  const Motion* motion_;
  const HandMap& map_;
  std::vector<int> source_joints_;
};

// The source joint of every query finger joint of `query_arm` (-1: none, stays at rest), by
// finger and phalanx (finger_retarget.h).
std::vector<int> source_joints_for(const Skeleton& query, const ArmRig& query_arm,
                                   const TakeContext& source, Side source_side) {
  std::vector<int> joints;
  for (const FingerJointPair& pair : retarget_finger_joints(
           query, query_arm, source.motion->skeleton, source.rig->arm(source_side))) {
    joints.push_back(pair.source_joint);
  }
  return joints;
}

// Linear time warp of one chosen candidate onto its query segment: query frame j reads source
// frame u(j) = u0 + slope * (j - anchor). The segment's first and last frames map onto the
// candidate's, i.e. normalized time is preserved whatever the two frame rates; outside the
// segment the same line continues (used by blends and gaps).
struct Warp {
  const Sampler* sampler = nullptr;
  double u0 = 0;
  double slope = 0;
  int anchor = 0;
  // Re-centring (SynthesisOptions::anchor_weight ...): per slot, out = target * pow(P * mean^-1,
  // gain); empty: none.
  Pose target, mean_inverse;
  double gain = 1;

  double source_frame(int j) const { return u0 + slope * (j - anchor); }

  void sample(int j, Pose* pose) const {
    sampler->sample(source_frame(j), pose);
    if (target.empty()) return;
    for (size_t k = 0; k < pose->size(); ++k) {
      (*pose)[k] = target[k] * rotation_power((*pose)[k] * mean_inverse[k], gain);
    }
  }

  static Eigen::Quaterniond rotation_power(Eigen::Quaterniond q, double gain) {
    if (gain == 1) return q;
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const double s = q.vec().norm();
    if (s < 1e-12) return Eigen::Quaterniond::Identity();
    const double half = gain * std::atan2(s, q.w());
    Eigen::Quaterniond out;
    out.w() = std::cos(half);
    out.vec() = q.vec() * (std::sin(half) / s);
    return out;
  }
};

Warp make_warp(const Sampler& sampler, const Segment& segment, const FingerCandidate& candidate,
               double query_frame_time, double time_warp) {
  Warp warp;
  warp.sampler = &sampler;
  warp.anchor = segment.first_frame;
  const int query_span = segment.last_frame - segment.first_frame;
  const int source_span = candidate.last_frame - candidate.first_frame;
  const double real_time = query_frame_time / sampler.frame_time();
  if (query_span > 0) {
    warp.u0 = candidate.first_frame;
    warp.slope =
        time_warp * (static_cast<double>(source_span) / query_span) + (1 - time_warp) * real_time;
  } else {
    // One query frame: the candidate's temporal middle, real-time speed around it.
    warp.u0 = candidate.first_frame + 0.5 * source_span;
    warp.slope = query_frame_time / sampler.frame_time();
  }
  return warp;
}

// ---------------------------------------------------------------------------------------------
// Euler channels from local rotations, continuous along a track.

double unwrap_near(double angle, double previous) {
  return angle - 2 * M_PI * std::round((angle - previous) / (2 * M_PI));
}

// R = R_a0(e0) R_a1(e1) R_a2(e2) for three distinct axes; of the two solutions (mod 2 pi), the one
// nearest `previous`.
Eigen::Vector3d euler_nearest(const Eigen::Matrix3d& rotation, const int axes[3],
                              const Eigen::Vector3d& previous) {
  const Eigen::Vector3d first = rotation.eulerAngles(axes[0], axes[1], axes[2]);
  const Eigen::Vector3d second(first[0] + M_PI, M_PI - first[1], first[2] + M_PI);
  Eigen::Vector3d a, b;
  for (int i = 0; i < 3; ++i) {
    a[i] = unwrap_near(first[i], previous[i]);
    b[i] = unwrap_near(second[i], previous[i]);
  }
  return (a - previous).squaredNorm() <= (b - previous).squaredNorm() ? a : b;
}

// Where one joint's rotation channels live and how to fill them.
class RotationWriter {
 public:
  explicit RotationWriter(const Joint& joint) : axis_(joint.axis) {
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      if (!is_rotation(joint.channels[c])) continue;
      columns_.push_back(joint.first_channel + static_cast<int>(c));
      axes_.push_back(channel_axis(joint.channels[c]));
    }
  }

  // Writes the channels of `local` (the joint's local rotation, axis pre-rotation included) into
  // row. Three channels: exact. Fewer: the rotation is projected (two: the third angle of the
  // completed order is dropped; one: the twist about that axis).
  void write(const Eigen::Quaterniond& local, double* row) {
    if (columns_.empty()) return;
    Eigen::Quaterniond r = local;
    if (axis_.w() != 1.0) r = axis_.conjugate() * local * axis_;
    if (columns_.size() == 1) {
      const int a = axes_[0];
      const double angle = unwrap_near(2.0 * std::atan2(r.vec()[a], r.w()), previous_[0]);
      previous_[0] = angle;
      row[columns_[0]] = angle;
      return;
    }
    int order[3] = {axes_[0], axes_[1], 3 - axes_[0] - axes_[1]};
    if (columns_.size() == 3) order[2] = axes_[2];
    if (columns_.size() == 2) previous_[2] = 0;
    const Eigen::Vector3d angles = euler_nearest(r.toRotationMatrix(), order, previous_);
    previous_ = angles;
    for (size_t c = 0; c < columns_.size(); ++c) row[columns_[c]] = angles[static_cast<int>(c)];
  }

 private:
  Eigen::Quaterniond axis_;
  std::vector<int> columns_;
  std::vector<int> axes_;
  Eigen::Vector3d previous_ = Eigen::Vector3d::Zero();
};

// ---------------------------------------------------------------------------------------------
// One hand: costs, path, warped and blended track.

double median(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<long>(mid), values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + static_cast<long>(mid));
  return 0.5 * (lower + upper);
}

double pose_distance(const Pose& a, const Pose& b) {
  double sum = 0;
  for (size_t k = 0; k < a.size(); ++k) sum += rotation_angle(a[k], b[k]);
  return sum;
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

struct HandSetup {
  std::vector<Slot> slots;
  // [segment][candidate]
  std::vector<std::vector<std::unique_ptr<Sampler>>> samplers;
};

struct HandResult {
  std::vector<int> chosen;
  double cost = 0;
  double match_scale = 1;
  double seam_scale = 1;
};

Result<HandResult> choose_for_hand(const std::vector<QuerySegmentMatches>& matches,
                                   const HandSetup& setup, double query_frame_time,
                                   const SynthesisOptions& options) {
  HandResult result;
  const size_t m = matches.size();
  std::vector<std::vector<double>> match_costs(m);
  std::vector<double> all_match;
  std::vector<std::vector<Pose>> first_poses(m), last_poses(m);
  for (size_t i = 0; i < m; ++i) {
    const Segment& segment = matches[i].segment;
    for (size_t c = 0; c < matches[i].candidates.size(); ++c) {
      const FingerCandidate& candidate = matches[i].candidates[c];
      match_costs[i].push_back(candidate.distance);
      all_match.push_back(candidate.distance);
      const Sampler& sampler = *setup.samplers[i][c];
      const Warp warp = make_warp(sampler, segment, candidate, query_frame_time, options.time_warp);
      Pose first, last;
      sampler.sample(warp.source_frame(segment.first_frame), &first);
      sampler.sample(warp.source_frame(segment.last_frame), &last);
      first_poses[i].push_back(std::move(first));
      last_poses[i].push_back(std::move(last));
    }
  }
  std::vector<Eigen::MatrixXd> seams;
  std::vector<double> all_seam;
  for (size_t i = 0; i + 1 < m; ++i) {
    Eigen::MatrixXd seam(last_poses[i].size(), first_poses[i + 1].size());
    for (Eigen::Index p = 0; p < seam.rows(); ++p) {
      for (Eigen::Index c = 0; c < seam.cols(); ++c) {
        seam(p, c) = pose_distance(last_poses[i][p], first_poses[i + 1][c]);
        all_seam.push_back(seam(p, c));
      }
    }
    seams.push_back(std::move(seam));
  }
  if (options.normalize_costs) {
    const double match_median = median(all_match);
    const double seam_median = median(all_seam);
    if (match_median > 0) result.match_scale = match_median;
    if (seam_median > 0) result.seam_scale = seam_median;
  }
  for (std::vector<double>& costs : match_costs) {
    for (double& cost : costs) cost /= result.match_scale;
  }
  for (Eigen::MatrixXd& seam : seams) seam /= result.seam_scale;
  MOTIONDB_TRY(const CandidatePath path,
               choose_candidates(match_costs, seams, options.transition_weight));
  result.chosen = path.chosen;
  result.cost = path.total_cost;
  return result;
}

// Weighted chordal mean of unit quaternions (signs aligned with the first); identity when the
// weights sum to zero.
Eigen::Quaterniond mean_rotation(const std::vector<Eigen::Quaterniond>& rotations,
                                 const std::vector<double>& weights) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (size_t n = 0; n < rotations.size(); ++n) {
    Eigen::Vector4d q = rotations[n].coeffs();
    if (q.dot(rotations[0].coeffs()) < 0) q = -q;
    sum += weights[n] * q;
  }
  if (sum.norm() < 1e-12) return Eigen::Quaterniond::Identity();
  sum.normalize();
  return Eigen::Quaterniond(sum[3], sum[0], sum[1], sum[2]);
}

Pose mean_pose(const std::vector<Pose>& poses, const std::vector<double>& weights) {
  Pose mean(poses.empty() ? 0 : poses[0].size());
  std::vector<Eigen::Quaterniond> column(poses.size());
  for (size_t k = 0; k < mean.size(); ++k) {
    for (size_t n = 0; n < poses.size(); ++n) column[n] = poses[n][k];
    mean[k] = mean_rotation(column, weights);
  }
  return mean;
}

// The mean pose of a warped candidate over its query segment (9 evenly spaced times from its
// first to its last frame; one for a one-frame segment).
Pose segment_mean_pose(const Warp& warp, const Segment& segment) {
  const int span = segment.last_frame - segment.first_frame;
  const int samples = span == 0 ? 1 : 9;
  std::vector<Pose> poses(static_cast<size_t>(samples));
  for (int n = 0; n < samples; ++n) {
    const double x = samples == 1 ? segment.first_frame
                                  : segment.first_frame + span * static_cast<double>(n) / (samples - 1);
    warp.sampler->sample(warp.u0 + warp.slope * (x - warp.anchor), &poses[n]);
  }
  return mean_pose(poses, std::vector<double>(poses.size(), 1.0));
}

bool recentres(const SynthesisOptions& options) {
  return options.anchor_weight > 0 || options.anchor_confidence > 0 || options.pose_average > 1 ||
         options.motion_gain != 1 || options.match_speed > 0;
}

// Mean over (step, slot) of the rotation between consecutive poses, per second.
double mean_speed(const std::vector<Pose>& track, double frame_time) {
  double sum = 0;
  std::int64_t count = 0;
  for (size_t f = 1; f < track.size(); ++f) {
    for (size_t k = 0; k < track[f].size(); ++k) {
      sum += rotation_angle(track[f - 1][k], track[f][k]);
      ++count;
    }
  }
  return count == 0 ? 0.0 : sum / (static_cast<double>(count) * frame_time);
}

// The mean finger speed of the source takes (at most 2,000 steps each), weighted by frames.
double source_speed(const std::vector<std::unique_ptr<Sampler>>& samplers) {
  double sum = 0, weight = 0;
  for (const std::unique_ptr<Sampler>& sampler : samplers) {
    const int steps = std::min(sampler->num_frames() - 1, 2000);
    if (steps < 1) continue;
    std::vector<Pose> track(static_cast<size_t>(steps) + 1);
    for (int n = 0; n <= steps; ++n) sampler->sample(n, &track[n]);
    sum += mean_speed(track, sampler->frame_time()) * sampler->num_frames();
    weight += sampler->num_frames();
  }
  return weight > 0 ? sum / weight : 0.0;
}

// Fills each chosen warp's target and mean_inverse (SynthesisOptions, "Re-centring").
void recentre_warps(const std::vector<QuerySegmentMatches>& matches, const HandSetup& setup,
                    const std::vector<int>& chosen, double frame_time,
                    const SynthesisOptions& options, const Pose& anchor,
                    std::vector<Warp>* warps) {
  const size_t m = matches.size();
  std::vector<std::vector<Pose>> means(m);
  std::vector<double> distances;
  for (size_t i = 0; i < m; ++i) {
    for (size_t c = 0; c < matches[i].candidates.size(); ++c) {
      const Warp warp = make_warp(*setup.samplers[i][c], matches[i].segment,
                                  matches[i].candidates[c], frame_time, options.time_warp);
      means[i].push_back(segment_mean_pose(warp, matches[i].segment));
      distances.push_back(matches[i].candidates[c].distance);
    }
  }
  const double scale = std::max(median(distances), 1e-12);
  for (size_t i = 0; i < m; ++i) {
    const int c = chosen[i];
    std::vector<Pose> poses{means[i][c]};
    std::vector<double> weights{1.0 / (0.1 + matches[i].candidates[c].distance / scale)};
    for (size_t o = 0; o < matches[i].candidates.size() &&
                       static_cast<int>(poses.size()) < options.pose_average;
         ++o) {
      if (static_cast<int>(o) == c) continue;
      poses.push_back(means[i][o]);
      weights.push_back(1.0 / (0.1 + matches[i].candidates[o].distance / scale));
    }
    const Pose centre = mean_pose(poses, weights);
    const double beta =
        std::clamp(options.anchor_weight +
                       options.anchor_confidence * (matches[i].candidates[c].distance / scale - 1),
                   0.0, 1.0);
    Warp& warp = (*warps)[i];
    warp.gain = options.motion_gain;
    warp.target.resize(centre.size());
    warp.mean_inverse.resize(centre.size());
    for (size_t k = 0; k < centre.size(); ++k) {
      warp.target[k] = slerp_shortest(centre[k], anchor[k], beta);
      warp.mean_inverse[k] = means[i][c][k].conjugate();
    }
  }
}

// The anchor of re-centring: the mean pose, carried to the query hand, over the frames (at most
// 2,000 evenly spaced per take) of every take and hand the candidates come from, each take
// weighted by its frame count. With one source take this is that take's mean finger pose.
Pose source_mean_pose(const std::vector<std::unique_ptr<Sampler>>& samplers) {
  std::vector<Pose> poses;
  std::vector<double> weights;
  for (const std::unique_ptr<Sampler>& sampler : samplers) {
    const int frames = sampler->num_frames();
    const int samples = std::min(frames, 2000);
    std::vector<Pose> own(static_cast<size_t>(samples));
    for (int n = 0; n < samples; ++n) {
      sampler->sample(samples == 1 ? 0.0 : static_cast<double>(n) * (frames - 1) / (samples - 1),
                      &own[n]);
    }
    poses.push_back(mean_pose(own, std::vector<double>(own.size(), 1.0)));
    weights.push_back(frames);
  }
  return mean_pose(poses, weights);
}

// The hand's local rotations for every query frame ([frame][slot]). Frame j belongs to the
// segment containing it; frames in a gap, to the segment before; frames before the first segment,
// to the first. Around each seam (centred between the last frame of one owner and the first of
// the next) the two warps are cross-faded with a smoothstep weight over the blend window.
// The chosen candidate's warp per segment, re-centred when the options ask for it.
std::vector<Warp> hand_warps(const std::vector<QuerySegmentMatches>& matches,
                             const HandSetup& setup, const std::vector<int>& chosen,
                             double frame_time, const SynthesisOptions& options,
                             const Pose& anchor) {
  std::vector<Warp> warps(matches.size());
  for (size_t i = 0; i < matches.size(); ++i) {
    const int c = chosen[i];
    warps[i] = make_warp(*setup.samplers[i][c], matches[i].segment, matches[i].candidates[c],
                         frame_time, options.time_warp);
  }
  if (recentres(options)) {
    recentre_warps(matches, setup, chosen, frame_time, options, anchor, &warps);
  }
  return warps;
}

std::vector<Pose> synthesize_hand(const std::vector<QuerySegmentMatches>& matches,
                                  const std::vector<Warp>& warps, int num_frames,
                                  double frame_time, double blend_seconds) {
  const size_t m = matches.size();
  std::vector<int> own_first(m), own_last(m);
  for (size_t i = 0; i < m; ++i) {
    own_first[i] = i == 0 ? 0 : matches[i].segment.first_frame;
    own_last[i] = i + 1 < m ? matches[i + 1].segment.first_frame - 1 : num_frames - 1;
  }
  // Seam i lies between owners i and i + 1.
  std::vector<double> centre(m > 0 ? m - 1 : 0), half(m > 0 ? m - 1 : 0);
  const double half_window = 0.5 * blend_seconds / frame_time;
  for (size_t i = 0; i + 1 < m; ++i) {
    centre[i] = own_first[i + 1] - 0.5;
    const double left = 0.5 * (own_last[i] - own_first[i] + 1);
    const double right = 0.5 * (own_last[i + 1] - own_first[i + 1] + 1);
    half[i] = std::min({half_window, left, right});
  }

  std::vector<Pose> track(static_cast<size_t>(num_frames));
  Pose other_pose;
  for (size_t i = 0; i < m; ++i) {
    for (int j = own_first[i]; j <= own_last[i]; ++j) {
      Pose& pose = track[j];
      warps[i].sample(j, &pose);
      if (i + 1 < m && j > centre[i] - half[i]) {
        warps[i + 1].sample(j, &other_pose);
        const double w = smoothstep((j - (centre[i] - half[i])) / (2 * half[i]));
        for (size_t k = 0; k < pose.size(); ++k)
          pose[k] = slerp_shortest(pose[k], other_pose[k], w);
      } else if (i > 0 && j < centre[i - 1] + half[i - 1]) {
        warps[i - 1].sample(j, &other_pose);
        const double w = smoothstep((j - (centre[i - 1] - half[i - 1])) / (2 * half[i - 1]));
        for (size_t k = 0; k < pose.size(); ++k)
          pose[k] = slerp_shortest(other_pose[k], pose[k], w);
      }
    }
  }
  return track;
}

// Which take (and side of it) provides the chains attached to a finger-less query side.
std::optional<std::pair<std::int64_t, Side>> attachment_source(
    const std::array<std::vector<QuerySegmentMatches>, 2>& matches, Side side) {
  if (!matches[static_cast<int>(side)].empty()) {
    const FingerCandidate& first = matches[static_cast<int>(side)][0].candidates[0];
    return std::make_pair(first.take_id, first.hand);
  }
  if (!matches[static_cast<int>(other(side))].empty()) {
    const FingerCandidate& first = matches[static_cast<int>(other(side))][0].candidates[0];
    return std::make_pair(first.take_id, first.hand);
  }
  return std::nullopt;
}

}  // namespace

struct CandidateRotations::State {
  std::function<Result<FingerSource>(std::int64_t)> fetch;
  SourceCache cache;
  const Motion* query;
  const HandRig* query_rig;
  TakeContext query_context;
  double time_warp;
  std::map<std::tuple<std::int64_t, int, int>, std::unique_ptr<HandMap>> maps;
  std::map<std::tuple<std::int64_t, int, int>, std::vector<int>> joints;

  State(const Motion& q, const HandRig& rig, std::function<Result<FingerSource>(std::int64_t)> f,
        double warp)
      : fetch(std::move(f)),
        cache(fetch),
        query(&q),
        query_rig(&rig),
        query_context(&q, &rig),
        time_warp(warp) {}
};

CandidateRotations::CandidateRotations(
    const Motion& query, const HandRig& query_rig,
    std::function<Result<FingerSource>(std::int64_t take_id)> sources, double time_warp)
    : state_(std::make_unique<State>(query, query_rig, std::move(sources), time_warp)) {}

CandidateRotations::~CandidateRotations() = default;

Result<std::vector<std::vector<Eigen::Quaterniond>>> CandidateRotations::rotations(
    const Segment& segment, const FingerCandidate& candidate) {
  State& st = *state_;
  const int side = static_cast<int>(segment.hand);
  const std::string where = std::string(kWhere) + ": " + side_name(segment.hand) +
                            " segment " + std::to_string(segment.first_frame) + ".." +
                            std::to_string(segment.last_frame);
  if (!st.query_rig->arm(segment.hand).has_fingers()) {
    return invalid(where, "the query hand has no finger joints");
  }
  if (segment.first_frame < 0 || segment.last_frame < segment.first_frame ||
      segment.last_frame >= st.query->num_frames()) {
    return invalid(where, "outside the query's " + std::to_string(st.query->num_frames()) +
                              " frames");
  }
  MOTIONDB_TRY(TakeContext * take, st.cache.get(candidate.take_id, where));
  if (candidate.first_frame < 0 || candidate.last_frame < candidate.first_frame ||
      candidate.last_frame >= take->motion->num_frames() ||
      !take->rig->arm(candidate.hand).has_fingers()) {
    return invalid(where, "candidate frames " + std::to_string(candidate.first_frame) + ".." +
                              std::to_string(candidate.last_frame) + " of take " +
                              std::to_string(candidate.take_id) +
                              " are outside it or its hand has no fingers");
  }
  std::unique_ptr<HandMap>& map = st.maps[std::make_tuple(
      candidate.take_id, static_cast<int>(candidate.hand), side)];
  if (!map) {
    map = std::make_unique<HandMap>(
        make_hand_map(take, candidate.hand, &st.query_context, segment.hand));
  }
  std::vector<int>& joints =
      st.joints[std::make_tuple(candidate.take_id, static_cast<int>(candidate.hand), side)];
  if (joints.empty()) {
    joints = source_joints_for(st.query->skeleton, st.query_rig->arm(segment.hand), *take,
                               candidate.hand);
  }
  const Sampler sampler(*take, joints, *map);
  const Warp warp = make_warp(sampler, segment, candidate, st.query->frame_time, st.time_warp);
  std::vector<std::vector<Eigen::Quaterniond>> out(
      static_cast<size_t>(segment.last_frame - segment.first_frame + 1));
  for (int j = segment.first_frame; j <= segment.last_frame; ++j) {
    warp.sample(j, &out[static_cast<size_t>(j - segment.first_frame)]);
  }
  return out;
}

SynthesisOptions recommended_synthesis_options() {
  SynthesisOptions options;
  options.anchor_weight = 0.6;
  options.match_speed = 1.0;
  return options;
}

Eigen::Quaterniond slerp_shortest(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b,
                                  double t) {
  Eigen::Vector4d qa = a.coeffs();
  Eigen::Vector4d qb = b.coeffs();
  if (qa.dot(qb) < 0) qb = -qb;
  // The angle between the two 4-vectors, accurate also when they are nearly equal.
  const double angle = 2.0 * std::atan2((qa - qb).norm(), (qa + qb).norm());
  Eigen::Vector4d mixed;
  if (angle < 1e-9) {
    mixed = (1 - t) * qa + t * qb;
  } else {
    const double s = std::sin(angle);
    mixed = (std::sin((1 - t) * angle) / s) * qa + (std::sin(t * angle) / s) * qb;
  }
  Eigen::Quaterniond out;
  out.coeffs() = mixed.normalized();
  return out;
}

Result<CandidatePath> choose_candidates(const std::vector<std::vector<double>>& match_costs,
                                        const std::vector<Eigen::MatrixXd>& seam_costs,
                                        double transition_weight) {
  const std::string where = "choose_candidates";
  CandidatePath path;
  const size_t m = match_costs.size();
  if (m == 0) return path;
  if (!std::isfinite(transition_weight) || transition_weight < 0) {
    return invalid(where, "transition weight must be finite and >= 0");
  }
  if (seam_costs.size() != m - 1) {
    return invalid(where, std::to_string(m) + " steps need " + std::to_string(m - 1) +
                              " seam matrices, got " + std::to_string(seam_costs.size()));
  }
  for (size_t i = 0; i < m; ++i) {
    if (match_costs[i].empty()) return invalid(where, "step " + std::to_string(i) + " is empty");
    for (double cost : match_costs[i]) {
      if (!std::isfinite(cost)) {
        return invalid(where, "step " + std::to_string(i) + " has a non-finite match cost");
      }
    }
    if (i + 1 < m) {
      const Eigen::MatrixXd& seam = seam_costs[i];
      if (seam.rows() != static_cast<Eigen::Index>(match_costs[i].size()) ||
          seam.cols() != static_cast<Eigen::Index>(match_costs[i + 1].size())) {
        return invalid(where, "seam matrix " + std::to_string(i) + " is " +
                                  std::to_string(seam.rows()) + "x" + std::to_string(seam.cols()) +
                                  ", expected " + std::to_string(match_costs[i].size()) + "x" +
                                  std::to_string(match_costs[i + 1].size()));
      }
      if (!seam.allFinite()) {
        return invalid(where, "seam matrix " + std::to_string(i) + " has non-finite values");
      }
    }
  }

  std::vector<double> cost = match_costs[0];
  std::vector<std::vector<int>> back(m);
  for (size_t i = 1; i < m; ++i) {
    std::vector<double> next(match_costs[i].size());
    back[i].resize(match_costs[i].size());
    for (size_t c = 0; c < match_costs[i].size(); ++c) {
      double best = std::numeric_limits<double>::infinity();
      int best_p = 0;
      for (size_t p = 0; p < cost.size(); ++p) {
        const double value =
            cost[p] + transition_weight * seam_costs[i - 1](static_cast<Eigen::Index>(p),
                                                            static_cast<Eigen::Index>(c));
        if (value < best) {
          best = value;
          best_p = static_cast<int>(p);
        }
      }
      next[c] = best + match_costs[i][c];
      back[i][c] = best_p;
    }
    cost = std::move(next);
  }
  int last = 0;
  for (size_t c = 1; c < cost.size(); ++c) {
    if (cost[c] < cost[last]) last = static_cast<int>(c);
  }
  path.total_cost = cost[last];
  path.chosen.assign(m, 0);
  path.chosen[m - 1] = last;
  for (size_t i = m - 1; i > 0; --i) path.chosen[i - 1] = back[i][path.chosen[i]];
  return path;
}

Result<SynthesisResult> synthesize_fingers(
    const Motion& query, const HandRig& query_rig,
    const std::array<std::vector<QuerySegmentMatches>, 2>& matches,
    const std::function<Result<FingerSource>(std::int64_t take_id)>& sources,
    const SynthesisOptions& options) {
  MOTIONDB_TRY_STATUS(check_options(options));
  MOTIONDB_TRY_STATUS(check_motion(query, std::string(kWhere) + ": query"));
  MOTIONDB_TRY_STATUS(check_rig(query_rig, query.skeleton, std::string(kWhere) + ": query rig"));
  for (int s = 0; s < 2; ++s) {
    const Side side = static_cast<Side>(s);
    if (!matches[s].empty() && query_rig.arms[s].wrist < 0) {
      return invalid(kWhere, std::string("query rig has no ") + side_name(side) +
                                 " wrist, but that hand has segments");
    }
    MOTIONDB_TRY_STATUS(check_segments(matches[s], side, query.num_frames()));
  }

  // Every candidate's take, checked against the candidate.
  SourceCache cache(sources);
  for (int s = 0; s < 2; ++s) {
    const Side side = static_cast<Side>(s);
    for (size_t i = 0; i < matches[s].size(); ++i) {
      for (size_t c = 0; c < matches[s][i].candidates.size(); ++c) {
        const FingerCandidate& candidate = matches[s][i].candidates[c];
        const std::string where = candidate_where(side, i, c);
        MOTIONDB_TRY(const TakeContext* take, cache.get(candidate.take_id, where));
        if (candidate.last_frame >= take->motion->num_frames()) {
          return invalid(where, "frames " + std::to_string(candidate.first_frame) + ".." +
                                    std::to_string(candidate.last_frame) + " outside take " +
                                    std::to_string(candidate.take_id) + " (" +
                                    std::to_string(take->motion->num_frames()) + " frames)");
        }
        if (!take->rig->arm(candidate.hand).has_fingers()) {
          return invalid(where, "take " + std::to_string(candidate.take_id) + " has no " +
                                    side_name(candidate.hand) + " finger joints");
        }
      }
    }
  }

  // One alignment per (take, source side, query side), from the query's own arms (attaching
  // fingers leaves them as they are).
  TakeContext query_context(&query, &query_rig);
  std::map<std::tuple<std::int64_t, int, int>, std::unique_ptr<HandMap>> hand_maps;
  auto hand_map = [&](std::int64_t take_id, TakeContext* take, Side source_side,
                      Side query_side) -> const HandMap* {
    std::unique_ptr<HandMap>& map = hand_maps[std::make_tuple(
        take_id, static_cast<int>(source_side), static_cast<int>(query_side))];
    if (!map) {
      map = std::make_unique<HandMap>(make_hand_map(take, source_side, &query_context, query_side));
    }
    return map.get();
  };

  // Attach chains where the query side has none (and some candidate can provide them).
  std::array<std::optional<AttachPlan>, 2> plans;
  for (int s = 0; s < 2; ++s) {
    const Side side = static_cast<Side>(s);
    const ArmRig& arm = query_rig.arms[s];
    if (arm.wrist < 0 || arm.has_fingers()) continue;
    const auto source = attachment_source(matches, side);
    if (!source) continue;
    MOTIONDB_TRY(TakeContext * take, cache.get(source->first, kWhere));
    AttachPlan plan;
    plan.source = take;
    plan.source_side = take->rig->arm(side).has_fingers() ? side : source->second;
    plan.map = hand_map(source->first, take, plan.source_side, side);
    plans[s] = plan;
  }
  SynthesisResult result;
  if (plans[0] || plans[1]) {
    MOTIONDB_TRY(Output attached, attach_fingers(query, query_rig, plans));
    result.motion = std::move(attached.motion);
    result.rig = std::move(attached.rig);
  } else {
    result.motion = query;
    result.rig = query_rig;
  }
  for (int s = 0; s < 2; ++s) result.report.attached[s] = plans[s].has_value();

  // Per hand: samplers, path, track, channels.
  for (int s = 0; s < 2; ++s) {
    const Side side = static_cast<Side>(s);
    if (matches[s].empty()) continue;
    HandSetup setup;
    setup.slots = hand_slots(result.rig, side);
    setup.samplers.resize(matches[s].size());
    // Query finger joint <- source joint, by finger and phalanx, once per (take, source hand).
    std::map<std::pair<std::int64_t, int>, std::vector<int>> paired;
    for (size_t i = 0; i < matches[s].size(); ++i) {
      for (const FingerCandidate& candidate : matches[s][i].candidates) {
        MOTIONDB_TRY(TakeContext * take, cache.get(candidate.take_id, kWhere));
        const HandMap* map = hand_map(candidate.take_id, take, candidate.hand, side);
        std::vector<int>& joints =
            paired[std::make_pair(candidate.take_id, static_cast<int>(candidate.hand))];
        if (joints.empty()) {
          joints = source_joints_for(result.motion.skeleton, result.rig.arm(side), *take,
                                     candidate.hand);
        }
        setup.samplers[i].push_back(std::make_unique<Sampler>(*take, joints, *map));
      }
    }
    MOTIONDB_TRY(const HandResult chosen,
                 choose_for_hand(matches[s], setup, query.frame_time, options));
    result.report.chosen[s] = chosen.chosen;
    result.report.total_cost += chosen.cost;
    result.report.match_cost_scale[s] = chosen.match_scale;
    result.report.seam_cost_scale[s] = chosen.seam_scale;

    Pose anchor;
    std::vector<std::unique_ptr<Sampler>> whole_takes;
    if (recentres(options)) {
      std::set<std::pair<std::int64_t, int>> seen;
      for (const QuerySegmentMatches& segment : matches[s]) {
        for (const FingerCandidate& candidate : segment.candidates) {
          if (!seen.insert({candidate.take_id, static_cast<int>(candidate.hand)}).second) continue;
          MOTIONDB_TRY(TakeContext * take, cache.get(candidate.take_id, kWhere));
          const HandMap* map = hand_map(candidate.take_id, take, candidate.hand, side);
          whole_takes.push_back(std::make_unique<Sampler>(
              *take, paired[std::make_pair(candidate.take_id, static_cast<int>(candidate.hand))],
              *map));
        }
      }
      anchor = source_mean_pose(whole_takes);
    }
    std::vector<Warp> warps =
        hand_warps(matches[s], setup, chosen.chosen, query.frame_time, options, anchor);
    const auto track_at_gain = [&](double gain) {
      for (Warp& warp : warps) warp.gain = gain;
      return synthesize_hand(matches[s], warps, query.num_frames(), query.frame_time,
                             options.blend_seconds);
    };
    double gain = options.motion_gain;
    if (recentres(options) && options.match_speed > 0) {
      const double wanted = options.match_speed * source_speed(whole_takes);
      const double still = mean_speed(track_at_gain(0), query.frame_time);
      const double moving = mean_speed(track_at_gain(1), query.frame_time);
      gain = moving > still ? std::clamp((wanted - still) / (moving - still), 0.25, 4.0) : 1.0;
    }
    if (recentres(options)) result.report.motion_gain[s] = gain;
    const std::vector<Pose> track = track_at_gain(gain);
    std::vector<RotationWriter> writers;
    for (const Slot& slot : setup.slots) {
      writers.emplace_back(result.motion.skeleton.joints[slot.joint]);
    }
    for (int f = 0; f < query.num_frames(); ++f) {
      double* row = result.motion.channels.row(f).data();
      for (size_t k = 0; k < writers.size(); ++k) writers[k].write(track[f][k], row);
    }
  }
  return result;
}

}  // namespace motiondb
