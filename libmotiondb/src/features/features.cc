#include "motiondb/features.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>

namespace motiondb {

namespace {

struct BaseDef {
  const char* name;
  const char* unit;
  const char* definition;
};

constexpr BaseDef kBase[kNumBaseFeatures] = {
    {"wrist_path_length", "arm", "sum of |p(t+1)-p(t)| of the wrist"},
    {"elbow_path_length", "arm", "sum of |p(t+1)-p(t)| of the elbow"},
    {"shoulder_path_length", "arm", "sum of |p(t+1)-p(t)| of the shoulder"},
    {"wrist_orientation_distance", "rad",
     "sum of the geodesic angles between consecutive wrist orientations"},
    {"elbow_orientation_distance", "rad",
     "sum of the geodesic angles between consecutive elbow orientations"},
    {"shoulder_orientation_distance", "rad",
     "sum of the geodesic angles between consecutive shoulder orientations"},
    {"wrist_mean_rotation", "rad", "mean angle of the wrist joint's local rotation"},
    {"elbow_mean_rotation", "rad", "mean angle of the elbow joint's local rotation"},
    {"shoulder_mean_rotation", "rad", "mean angle of the shoulder joint's local rotation"},
    {"wrist_mean_speed", "arm/s", "mean |v| of the wrist"},
    {"wrist_speed_distance", "arm/s", "sum of ||v(t+1)|-|v(t)||"},
    {"wrist_mean_acceleration", "arm/s^2", "mean |a| of the wrist"},
    {"wrist_acceleration_distance", "arm/s^2", "sum of ||a(t+1)|-|a(t)||"},
    {"wrist_mean_angular_speed", "rad/s", "mean |w| of the wrist orientation"},
    {"wrist_angular_speed_distance", "rad/s", "sum of ||w(t+1)|-|w(t)||"},
    {"wrist_mean_angular_acceleration", "rad/s^2", "mean |dw/dt| of the wrist orientation"},
    {"wrist_angular_acceleration_distance", "rad/s^2", "sum of ||dw/dt(t+1)|-|dw/dt(t)||"},
    {"wrist_spatial_extent", "arm", "diagonal of the bounding box of the wrist positions"},
    {"wrist_orientation_extent", "rad", "largest angle of a wrist orientation from their mean"},
    {"wrist_mean_curvature", "1/arm",
     "mean |v x a|/|v|^3 over frames faster than 0.05 arm/s, clamped at 100"},
    {"wrist_curvature_distance", "1/arm", "sum of |k(t+1)-k(t)|"},
    {"wrist_mean_height", "arm", "mean height of the wrist above the shoulder"},
    {"wrist_height_distance", "arm", "sum of |h(t+1)-h(t)|"},
};

struct ContextDef {
  const char* name;
  const char* definition;
};

// The 7 values of hand_context(), in order.
constexpr ContextDef kHandContext[kNumHandContextValues] = {
    {"wrist_path_length", "sum of |p(t+1)-p(t)| of the wrist"},
    {"wrist_mean_height", "mean height of the wrist above the shoulder"},
    {"wrist_mean_lateral", "mean lateral position of the wrist relative to the shoulder"},
    {"wrist_mean_forward", "mean forward position of the wrist relative to the shoulder"},
    {"wrist_displacement", "|p(last)-p(first)| of the wrist"},
    {"wrist_height_range", "max - min of the wrist's height above the shoulder"},
    {"wrist_lateral_range", "max - min of the wrist's lateral position relative to the shoulder"},
};

struct PoseDef {
  const char* name;
  const char* unit;
  const char* definition;
};

// The 9 wrist pose values of one frame, in order.
constexpr PoseDef kPose[9] = {
    {"wrist_lateral", "arm", "lateral position of the wrist relative to the shoulder"},
    {"wrist_height", "arm", "height of the wrist relative to the shoulder"},
    {"wrist_forward", "arm", "forward position of the wrist relative to the shoulder"},
    {"wrist_rot_x0", "1", "lateral component of the wrist's local x axis (rotation column 0)"},
    {"wrist_rot_y0", "1", "vertical component of the wrist's local x axis (rotation column 0)"},
    {"wrist_rot_z0", "1", "forward component of the wrist's local x axis (rotation column 0)"},
    {"wrist_rot_x1", "1", "lateral component of the wrist's local y axis (rotation column 1)"},
    {"wrist_rot_y1", "1", "vertical component of the wrist's local y axis (rotation column 1)"},
    {"wrist_rot_z1", "1", "forward component of the wrist's local y axis (rotation column 1)"},
};

std::vector<FeatureDef> make_defs() {
  std::vector<FeatureDef> defs;
  for (int i = 0; i < kNumBaseFeatures; ++i) {
    defs.push_back({i, kBase[i].name, kBase[i].unit, kBase[i].definition, "paper69"});
  }
  for (int i = 0; i < kNumBaseFeatures; ++i) {
    defs.push_back({kNumBaseFeatures + i, std::string("sq_") + kBase[i].name,
                    std::string("(") + kBase[i].unit + ")^2",
                    std::string("square of ") + kBase[i].name, "paper69"});
  }
  for (int i = 0; i < kNumBaseFeatures; ++i) {
    defs.push_back({2 * kNumBaseFeatures + i, std::string("exp_") + kBase[i].name, "1",
                    std::string("exp(-") + kBase[i].name + "), argument clamped to [-30, 30]",
                    "paper69"});
  }
  auto add = [&defs](std::string name, std::string unit, std::string definition,
                     const char* family) {
    const int index = static_cast<int>(defs.size());
    defs.push_back({index, std::move(name), std::move(unit), std::move(definition), family});
  };
  for (int i = 0; i < kNumBaseFeatures; ++i) {
    add(std::string("ctx_other_") + kBase[i].name, kBase[i].unit,
        std::string("the other hand's ") + kBase[i].name +
            ", mean over its segments of the same scheme weighted by their overlapping frames",
        "context");
  }
  for (const char* who : {"self", "other_window"}) {
    for (const ContextDef& c : kHandContext) {
      add(std::string("ctx_") + who + "_" + c.name, "arm",
          std::string(who == std::string("self") ? "this hand: " : "the other hand: ") +
              c.definition + ", over this segment's frames",
          "context");
    }
  }
  for (const char* frame : {"first", "middle", "last"}) {
    for (const PoseDef& p : kPose) {
      add(std::string("pose_") + frame + "_" + p.name, p.unit,
          std::string(p.definition) + ", at the segment's " + frame + " frame", "wrist_pose");
    }
  }
  return defs;
}

template <class T, class F>
double total_variation(const std::vector<T>& x, int first, int last, F distance) {
  double sum = 0;
  for (int t = first; t < last; ++t) sum += distance(x[t], x[t + 1]);
  return sum;
}

double path_length(const std::vector<Eigen::Vector3d>& p, int first, int last) {
  return total_variation(p, first, last, [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return (b - a).norm();
  });
}

double orientation_distance(const std::vector<Eigen::Quaterniond>& q, int first, int last) {
  return total_variation(q, first, last,
                         [](const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
                           return rotation_angle(a, b);
                         });
}

double mean_rotation(const std::vector<Eigen::Quaterniond>& q, int first, int last) {
  double sum = 0;
  for (int t = first; t <= last; ++t) sum += rotation_angle(q[t], Eigen::Quaterniond::Identity());
  return sum / (last - first + 1);
}

std::vector<double> norms(const std::vector<Eigen::Vector3d>& v) {
  std::vector<double> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) out[i] = v[i].norm();
  return out;
}

double mean(const std::vector<double>& x, int first, int last) {
  double sum = 0;
  for (int t = first; t <= last; ++t) sum += x[t];
  return sum / (last - first + 1);
}

double scalar_distance(const std::vector<double>& x, int first, int last) {
  return total_variation(x, first, last, [](double a, double b) { return std::abs(b - a); });
}

// Largest angle from the mean orientation; the mean is the principal eigenvector of sum q q^T
// (sign-invariant, Markley et al. 2007).
double orientation_extent(const std::vector<Eigen::Quaterniond>& q, int first, int last) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  for (int t = first; t <= last; ++t) m += q[t].coeffs() * q[t].coeffs().transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> solver(m);
  const Eigen::Vector4d top = solver.eigenvectors().col(3);
  const Eigen::Quaterniond mean_q(top[3], top[0], top[1], top[2]);
  double largest = 0;
  for (int t = first; t <= last; ++t) largest = std::max(largest, rotation_angle(q[t], mean_q));
  return largest;
}

}  // namespace

const std::vector<FeatureDef>& feature_defs() {
  static const std::vector<FeatureDef> defs = make_defs();
  return defs;
}

const std::vector<FeatureDef>& extra_feature_defs() {
  static const std::vector<FeatureDef> defs(feature_defs().begin() + kNumFeatures,
                                            feature_defs().end());
  return defs;
}

TrackDerivatives track_derivatives(const HandTrack& track) {
  TrackDerivatives d;
  const double dt = track.frame_time;
  std::vector<Eigen::Vector3d> wrist(track.wrist.size());
  for (size_t t = 0; t < wrist.size(); ++t) wrist[t] = track.wrist[t] / track.arm_length;
  d.velocity = differentiate(wrist, dt);
  d.acceleration = differentiate(d.velocity, dt);
  d.angular_velocity = angular_velocity(track.wrist_orientation, dt);
  d.angular_acceleration = differentiate(d.angular_velocity, dt);
  d.speed = norms(d.velocity);
  d.acceleration_norm = norms(d.acceleration);
  d.angular_speed = norms(d.angular_velocity);
  d.angular_acceleration_norm = norms(d.angular_acceleration);
  d.height.resize(wrist.size());
  for (size_t t = 0; t < wrist.size(); ++t) {
    d.height[t] = (track.wrist[t].y() - track.shoulder[t].y()) / track.arm_length;
  }
  d.curvature.resize(wrist.size());
  for (size_t t = 0; t < wrist.size(); ++t) {
    const double speed = d.velocity[t].norm();
    d.curvature[t] = speed < kCurvatureMinSpeed
                         ? 0.0
                         : std::min(kCurvatureMax, d.velocity[t].cross(d.acceleration[t]).norm() /
                                                       (speed * speed * speed));
  }
  return d;
}

Result<FeatureVector> compute_features(const HandTrack& track, const TrackDerivatives& d,
                                       const Segment& segment) {
  const int a = segment.first_frame;
  const int b = segment.last_frame;
  if (a < 0 || b < a || b >= track.num_frames() ||
      static_cast<int>(d.velocity.size()) != track.num_frames()) {
    return Error(ErrorCode::kInvalidInput, side_name(track.side),
                 "segment frames " + std::to_string(a) + ".." + std::to_string(b) +
                     " are outside the track's " + std::to_string(track.num_frames()) + " frames");
  }
  const double arm = track.arm_length;
  std::array<double, kNumBaseFeatures> f{};
  f[0] = path_length(track.wrist, a, b) / arm;
  f[1] = path_length(track.elbow, a, b) / arm;
  f[2] = path_length(track.shoulder, a, b) / arm;
  f[3] = orientation_distance(track.wrist_orientation, a, b);
  f[4] = orientation_distance(track.elbow_orientation, a, b);
  f[5] = orientation_distance(track.shoulder_orientation, a, b);
  f[6] = mean_rotation(track.wrist_local, a, b);
  f[7] = mean_rotation(track.elbow_local, a, b);
  f[8] = mean_rotation(track.shoulder_local, a, b);
  const std::vector<double>& speed = d.speed;
  const std::vector<double>& accel = d.acceleration_norm;
  const std::vector<double>& omega = d.angular_speed;
  const std::vector<double>& alpha = d.angular_acceleration_norm;
  f[9] = mean(speed, a, b);
  f[10] = scalar_distance(speed, a, b);
  f[11] = mean(accel, a, b);
  f[12] = scalar_distance(accel, a, b);
  f[13] = mean(omega, a, b);
  f[14] = scalar_distance(omega, a, b);
  f[15] = mean(alpha, a, b);
  f[16] = scalar_distance(alpha, a, b);
  Eigen::Vector3d low = track.wrist[a];
  Eigen::Vector3d high = track.wrist[a];
  for (int t = a; t <= b; ++t) {
    low = low.cwiseMin(track.wrist[t]);
    high = high.cwiseMax(track.wrist[t]);
  }
  f[17] = (high - low).norm() / arm;
  f[18] = orientation_extent(track.wrist_orientation, a, b);
  double curvature_sum = 0;
  int curvature_frames = 0;
  for (int t = a; t <= b; ++t) {
    if (speed[t] >= kCurvatureMinSpeed) {
      curvature_sum += d.curvature[t];
      ++curvature_frames;
    }
  }
  f[19] = curvature_frames > 0 ? curvature_sum / curvature_frames : 0.0;
  f[20] = scalar_distance(d.curvature, a, b);
  f[21] = mean(d.height, a, b);
  f[22] = scalar_distance(d.height, a, b);

  FeatureVector out;
  for (int i = 0; i < kNumBaseFeatures; ++i) {
    const double value = std::isfinite(f[i]) ? f[i] : 0.0;
    out[i] = value;
    out[kNumBaseFeatures + i] = value * value;
    out[2 * kNumBaseFeatures + i] = std::exp(-std::clamp(value, -30.0, 30.0));
  }
  return out;
}

Result<FeatureVector> compute_features(const HandTrack& track, const Segment& segment) {
  return compute_features(track, track_derivatives(track), segment);
}

Result<Eigen::VectorXd> jorg_features(const HandTrack& track, const Segment& segment) {
  const int a = segment.first_frame;
  const int b = segment.last_frame;
  if (a < 0 || b < a || b >= track.num_frames()) {
    return Error(ErrorCode::kInvalidInput, side_name(track.side),
                 "segment frames " + std::to_string(a) + ".." + std::to_string(b) +
                     " are outside the track's " + std::to_string(track.num_frames()) + " frames");
  }
  Eigen::VectorXd out(kNumJorgFeatures);
  int i = 0;
  for (int frame : {a, (a + b) / 2, b}) {
    const Eigen::Vector3d p = (track.wrist[frame] - track.shoulder[frame]) / track.arm_length;
    Eigen::Quaterniond q = track.wrist_orientation[frame].normalized();
    if (q.w() < 0) q.coeffs() *= -1.0;
    out.segment<3>(i) = p;
    out.segment<4>(i + 3) << q.w(), q.x(), q.y(), q.z();
    i += 7;
  }
  return out;
}

namespace {

Error outside_track(const HandTrack& track, int a, int b) {
  return Error(ErrorCode::kInvalidInput, side_name(track.side),
               "segment frames " + std::to_string(a) + ".." + std::to_string(b) +
                   " are outside the track's " + std::to_string(track.num_frames()) + " frames");
}

bool inside(const HandTrack& track, int a, int b) {
  return a >= 0 && b >= a && b < track.num_frames();
}

double finite_or_zero(double x) { return std::isfinite(x) ? x : 0.0; }

// Wrist minus shoulder at frame t in arm lengths, in the oriented frame: (lateral, height,
// forward).
Eigen::Vector3d oriented_wrist(const HandTrack& track, int t, double lateral_sign) {
  const Eigen::Vector3d p = (track.wrist[t] - track.shoulder[t]) / track.arm_length;
  return {lateral_sign * p.x(), p.y(), lateral_sign * p.z()};
}

double mean_shoulder_x(const HandTrack& track) {
  double sum = 0;
  for (const Eigen::Vector3d& p : track.shoulder) sum += p.x();
  return sum / static_cast<double>(track.shoulder.size());
}

}  // namespace

double take_lateral_sign(const HandTrack* left, const HandTrack* right) {
  if (right != nullptr && !right->shoulder.empty())
    return mean_shoulder_x(*right) >= 0 ? 1.0 : -1.0;
  if (left != nullptr && !left->shoulder.empty()) return mean_shoulder_x(*left) <= 0 ? 1.0 : -1.0;
  return 1.0;
}

Result<HandContextVector> hand_context(const HandTrack& track, int a, int b, double lateral_sign) {
  if (!inside(track, a, b)) return outside_track(track, a, b);
  HandContextVector c;
  c[0] = path_length(track.wrist, a, b) / track.arm_length;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d low = oriented_wrist(track, a, lateral_sign);
  Eigen::Vector3d high = low;
  for (int t = a; t <= b; ++t) {
    const Eigen::Vector3d p = oriented_wrist(track, t, lateral_sign);
    sum += p;
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  const Eigen::Vector3d mean_p = sum / (b - a + 1);
  c[1] = mean_p.y();
  c[2] = mean_p.x();
  c[3] = mean_p.z();
  c[4] = (track.wrist[b] - track.wrist[a]).norm() / track.arm_length;
  c[5] = high.y() - low.y();
  c[6] = high.x() - low.x();
  return HandContextVector(c.unaryExpr(&finite_or_zero));
}

Result<WristPoseFeatureVector> wrist_pose_features(const HandTrack& track, const Segment& segment,
                                                   double lateral_sign) {
  const int a = segment.first_frame;
  const int b = segment.last_frame;
  if (!inside(track, a, b)) return outside_track(track, a, b);
  const Eigen::Vector3d flip(lateral_sign, 1.0, lateral_sign);
  WristPoseFeatureVector out;
  int i = 0;
  for (const int frame : {a, (a + b) / 2, b}) {
    const Eigen::Matrix3d r = track.wrist_orientation[frame].normalized().toRotationMatrix();
    out.segment<3>(i) = oriented_wrist(track, frame, lateral_sign);
    out.segment<3>(i + 3) = flip.cwiseProduct(r.col(0));
    out.segment<3>(i + 6) = flip.cwiseProduct(r.col(1));
    i += 9;
  }
  return WristPoseFeatureVector(out.unaryExpr(&finite_or_zero));
}

BaseFeatureVector overlap_weighted_base_features(const std::vector<DescribedSegment>& segments,
                                                 Scheme scheme, Side hand, int a, int b) {
  BaseFeatureVector sum = BaseFeatureVector::Zero();
  double weight = 0;
  for (const DescribedSegment& s : segments) {
    if (s.scheme != scheme || s.segment.hand != hand) continue;
    const int overlap = std::min(b, s.segment.last_frame) - std::max(a, s.segment.first_frame) + 1;
    if (overlap <= 0) continue;
    sum += static_cast<double>(overlap) * s.features.head<kNumBaseFeatures>();
    weight += static_cast<double>(overlap);
  }
  if (weight == 0) return BaseFeatureVector::Zero();
  return BaseFeatureVector((sum / weight).unaryExpr(&finite_or_zero));
}

Result<ContextFeatureVector> context_features(const HandTrack& track, const HandTrack* other,
                                              const Segment& segment,
                                              const BaseFeatureVector& other_base,
                                              double lateral_sign) {
  const int a = segment.first_frame;
  const int b = segment.last_frame;
  ContextFeatureVector out = ContextFeatureVector::Zero();
  out.head<kNumBaseFeatures>() = other_base.unaryExpr(&finite_or_zero);
  MOTIONDB_TRY(const HandContextVector self, hand_context(track, a, b, lateral_sign));
  out.segment<kNumHandContextValues>(kNumBaseFeatures) = self;
  if (other != nullptr) {
    MOTIONDB_TRY(const HandContextVector theirs, hand_context(*other, a, b, lateral_sign));
    out.segment<kNumHandContextValues>(kNumBaseFeatures + kNumHandContextValues) = theirs;
  }
  return out;
}

Result<std::vector<DescribedSegment>> describe_take(const Motion& motion, const HandRig& rig,
                                                    const SegmentationOptions& options) {
  std::vector<DescribedSegment> out;
  if (motion.num_frames() == 0) return out;
  MOTIONDB_TRY(const ArmTracks tracks, extract_arm_tracks(motion, rig));
  auto track_of = [&tracks](Side side) { return tracks.arm(side); };
  // The paper's 69 of every segment first: the context reads the other hand's.
  for (Side side : {Side::kLeft, Side::kRight}) {
    const HandTrack* track = track_of(side);
    if (track == nullptr) continue;
    const TrackDerivatives derivatives = track_derivatives(*track);
    for (Scheme scheme : {Scheme::kFivePhase, Scheme::kTwoPhase}) {
      MOTIONDB_TRY(const std::vector<Segment> segments, scheme == Scheme::kFivePhase
                                                            ? segment_hand(*track, options)
                                                            : segment_two_phase(*track, options));
      for (const Segment& segment : segments) {
        MOTIONDB_TRY(const FeatureVector features, compute_features(*track, derivatives, segment));
        out.push_back({scheme, segment, features, ExtraFeatureVector::Zero()});
      }
    }
  }
  const double sign = take_lateral_sign(track_of(Side::kLeft), track_of(Side::kRight));
  for (DescribedSegment& s : out) {
    const Side hand = s.segment.hand;
    const Side other_side = hand == Side::kLeft ? Side::kRight : Side::kLeft;
    const HandTrack* other = track_of(other_side);
    const BaseFeatureVector other_base =
        other == nullptr
            ? BaseFeatureVector::Zero()
            : overlap_weighted_base_features(out, s.scheme, other_side, s.segment.first_frame,
                                             s.segment.last_frame);
    MOTIONDB_TRY(const ContextFeatureVector context,
                 context_features(*track_of(hand), other, s.segment, other_base, sign));
    MOTIONDB_TRY(const WristPoseFeatureVector pose,
                 wrist_pose_features(*track_of(hand), s.segment, sign));
    s.extra << context, pose;
  }
  return out;
}

}  // namespace motiondb
