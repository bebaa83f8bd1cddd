#include "motiondb/segmentation.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

namespace motiondb {

const char* phase_name(Phase phase) {
  switch (phase) {
    case Phase::kP1:
      return "P1";
    case Phase::kP2:
      return "P2";
    case Phase::kP3:
      return "P3";
    case Phase::kP4:
      return "P4";
    case Phase::kP5:
      return "P5";
    case Phase::kMotion:
      return "motion";
    case Phase::kHold:
      return "hold";
  }
  return "?";
}

Result<Phase> parse_phase(std::string_view name) {
  for (Phase phase :
       {Phase::kP1, Phase::kP2, Phase::kP3, Phase::kP4, Phase::kP5, Phase::kMotion, Phase::kHold}) {
    if (name == phase_name(phase)) return phase;
  }
  return Error(ErrorCode::kInvalidInput, "phase",
               "unknown phase '" + std::string(name) + "' (expected P1..P5, motion or hold)");
}

const char* scheme_name(Scheme scheme) {
  return scheme == Scheme::kFivePhase ? "five_phase" : "two_phase";
}

namespace {

// Each setting with its range: arm lengths (/s) and seconds, far wider than any capture needs,
// so that every size derived from them stays bounded.
struct OptionField {
  const char* key;
  double SegmentationOptions::*member;
  double max;
};

constexpr OptionField kOptionFields[] = {
    {"smoothing_seconds", &SegmentationOptions::smoothing_seconds, 2.0},
    {"distance_prominence", &SegmentationOptions::distance_prominence, 10.0},
    {"speed_prominence", &SegmentationOptions::speed_prominence, 100.0},
    {"distance_tolerance", &SegmentationOptions::distance_tolerance, 10.0},
    {"speed_tolerance", &SegmentationOptions::speed_tolerance, 100.0},
    {"static_speed", &SegmentationOptions::static_speed, 100.0},
    {"min_segment_seconds", &SegmentationOptions::min_segment_seconds, 60.0},
    {"rest_height_fraction", &SegmentationOptions::rest_height_fraction, 1.0},
    {"hold_speed", &SegmentationOptions::hold_speed, 100.0},
    {"rest_seconds", &SegmentationOptions::rest_seconds, 600.0},
    {"still_fraction", &SegmentationOptions::still_fraction, 1.0},
    {"glitch_speed", &SegmentationOptions::glitch_speed, 1000.0},
    {"glitch_seconds", &SegmentationOptions::glitch_seconds, 1.0},
    {"rest_distance", &SegmentationOptions::rest_distance, 10.0},
    {"gesture_reach", &SegmentationOptions::gesture_reach, 10.0},
};

}  // namespace

std::string SegmentationOptions::to_string() const {
  std::ostringstream out;
  out.precision(17);
  bool first = true;
  for (const OptionField& field : kOptionFields) {
    if (!first) out << ';';
    first = false;
    out << field.key << '=' << this->*field.member;
  }
  return out.str();
}

Result<SegmentationOptions> SegmentationOptions::parse(std::string_view text) {
  SegmentationOptions options;
  while (!text.empty()) {
    const size_t end = std::min(text.find(';'), text.size());
    const std::string_view item = text.substr(0, end);
    text.remove_prefix(std::min(end + 1, text.size()));
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    const std::string_view key = item.substr(0, eq);
    const OptionField* field = nullptr;
    for (const OptionField& candidate : kOptionFields) {
      if (key == candidate.key) field = &candidate;
    }
    if (field == nullptr || eq == std::string_view::npos) {
      return Error(ErrorCode::kInvalidInput, "segmentation options",
                   "unknown setting '" + std::string(item) + "'");
    }
    const std::string value(item.substr(eq + 1));
    double parsed = 0;
    const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), parsed);
    if (ec != std::errc() || ptr != value.data() + value.size()) {
      return Error(ErrorCode::kInvalidInput, "segmentation options",
                   "setting '" + std::string(key) + "' needs a number, got '" + value + "'");
    }
    options.*(field->member) = parsed;
  }
  MOTIONDB_TRY_STATUS(options.validate());
  return options;
}

Status SegmentationOptions::validate() const {
  for (const OptionField& field : kOptionFields) {
    const double value = this->*field.member;
    if (!(value >= 0 && value <= field.max)) {
      return Error(ErrorCode::kInvalidInput, "segmentation options",
                   "setting '" + std::string(field.key) + "' must lie in [0, " +
                       number_text(field.max) + "], got " + number_text(value));
    }
  }
  return {};
}

Result<HandTrack> extract_hand_track(const Motion& motion, const PoseTrack& poses,
                                     const HandRig& rig, Side side) {
  const ArmRig& arm = rig.arm(side);
  if (!arm.has_arm()) {
    return Error(ErrorCode::kNotFound, motion.skeleton.name,
                 std::string("no ") + side_name(side) + " arm (shoulder, elbow, wrist) in the rig");
  }
  MOTIONDB_TRY_STATUS(check_frame_time(motion.frame_time, motion.skeleton.name));
  HandTrack track;
  track.side = side;
  track.frame_time = motion.frame_time;
  const PoseTrack rest = rest_pose(motion.skeleton);
  track.arm_length = (rest.position(0, arm.elbow) - rest.position(0, arm.shoulder)).norm() +
                     (rest.position(0, arm.wrist) - rest.position(0, arm.elbow)).norm();
  if (!(track.arm_length > 0)) {
    return Error(ErrorCode::kInvalidInput, motion.skeleton.name,
                 std::string("the ") + side_name(side) + " arm has zero length at rest");
  }
  const int frames = poses.num_frames;
  for (auto* v : {&track.shoulder, &track.elbow, &track.wrist}) v->resize(frames);
  for (auto* v : {&track.shoulder_orientation, &track.elbow_orientation, &track.wrist_orientation,
                  &track.shoulder_local, &track.elbow_local, &track.wrist_local}) {
    v->resize(frames);
  }
  const Skeleton& skeleton = motion.skeleton;
  for (int f = 0; f < frames; ++f) {
    const double* row = motion.channels.row(f).data();
    track.shoulder[f] = poses.position(f, arm.shoulder);
    track.elbow[f] = poses.position(f, arm.elbow);
    track.wrist[f] = poses.position(f, arm.wrist);
    track.shoulder_orientation[f] = poses.orientation(f, arm.shoulder);
    track.elbow_orientation[f] = poses.orientation(f, arm.elbow);
    track.wrist_orientation[f] = poses.orientation(f, arm.wrist);
    track.shoulder_local[f] = joint_rotation(skeleton.joints[arm.shoulder], row);
    track.elbow_local[f] = joint_rotation(skeleton.joints[arm.elbow], row);
    track.wrist_local[f] = joint_rotation(skeleton.joints[arm.wrist], row);
  }
  return track;
}

Result<ArmTracks> extract_arm_tracks(const Motion& motion, const HandRig& rig) {
  ArmTracks out;
  out.frame_time = motion.frame_time;
  out.num_frames = motion.num_frames();
  if (motion.num_frames() == 0) return out;
  // Only the arms' joints (and their chains to the root) are posed: the hand tracks read nothing
  // else, and the poses of those joints are the same bits as a full pass's.
  std::vector<int> arm_joints;
  for (Side side : {Side::kLeft, Side::kRight}) {
    const ArmRig& arm = rig.arm(side);
    if (arm.has_arm()) arm_joints.insert(arm_joints.end(), {arm.shoulder, arm.elbow, arm.wrist});
  }
  const std::vector<char> wanted = joint_closure(motion.skeleton, arm_joints);
  PoseTrack poses = forward_kinematics(motion, wanted);
  root_relative_in_place(&poses, wanted);
  for (Side side : {Side::kLeft, Side::kRight}) {
    if (!rig.arm(side).has_arm()) continue;
    MOTIONDB_TRY(HandTrack track, extract_hand_track(motion, poses, rig, side));
    out.arms[static_cast<int>(side)] = std::move(track);
  }
  return out;
}

namespace {

std::vector<double> gaussian_smooth(const std::vector<double>& x, double sigma_frames) {
  if (!(sigma_frames >= 0.5) || x.size() < 3) return x;
  // Taps beyond the take's own length would only ever meet the renormalization below.
  const int radius =
      static_cast<int>(std::min(std::ceil(3 * sigma_frames), static_cast<double>(x.size() - 1)));
  std::vector<double> kernel(2 * radius + 1);
  for (int k = -radius; k <= radius; ++k) {
    kernel[k + radius] = std::exp(-0.5 * k * k / (sigma_frames * sigma_frames));
  }
  const int n = static_cast<int>(x.size());
  std::vector<double> out(n);
  for (int t = 0; t < n; ++t) {
    double sum = 0;
    double weight = 0;
    for (int k = -radius; k <= radius; ++k) {
      const int i = t + k;
      if (i < 0 || i >= n) continue;  // renormalized at the ends: no padding bias
      sum += kernel[k + radius] * x[i];
      weight += kernel[k + radius];
    }
    out[t] = sum / weight;
  }
  return out;
}

Eigen::Vector3d rest_position(const HandTrack& track, double fraction) {
  const int n = track.num_frames();
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  // Lowest wrist frames relative to the shoulder: arms hanging at the sides.
  auto height = [&](int f) { return track.wrist[f].y() - track.shoulder[f].y(); };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return height(a) < height(b); });
  const int count = std::max(1, static_cast<int>(std::round(fraction * n)));
  Eigen::Vector3d rest;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> values(count);
    for (int i = 0; i < count; ++i) values[i] = track.wrist[order[i]][axis];
    std::nth_element(values.begin(), values.begin() + count / 2, values.end());
    rest[axis] = values[count / 2];
  }
  return rest;
}

}  // namespace

int bridge_glitches(std::vector<Eigen::Vector3d>* positions, double frame_time, double max_speed,
                    int max_frames) {
  std::vector<Eigen::Vector3d>& p = *positions;
  const int n = static_cast<int>(p.size());
  if (!(max_speed > 0) || n < 2 || max_frames < 1) return 0;
  const double max_step = max_speed * frame_time;
  const int last_step = n - 2;  // step k goes from position k to k + 1
  const auto fast = [&](int k) { return (p[k + 1] - p[k]).norm() > max_step; };
  int bridged = 0;
  for (int k = 0; k <= last_step; ++k) {
    if (!fast(k)) continue;
    // A displaced burst of positions k+1 .. last makes a fast step into it (k) and one out of it
    // (last), at most max_frames apart, and the step after it is slow again.
    int last = k;
    for (int next = k + 1; next <= std::min(k + max_frames, last_step); ++next) {
      if (fast(next)) last = next;
    }
    if (last < last_step && fast(last + 1)) {  // fast for longer: motion, not a glitch
      while (last < last_step && fast(last + 1)) ++last;
      k = last;
      continue;
    }
    int first_bad = k + 1;
    int last_bad = last;
    if (last == k) {  // one fast step: a jump, unless an end frame is what is off
      if (k == 0) {
        first_bad = last_bad = 0;
      } else if (k == last_step) {
        first_bad = last_bad = n - 1;
      } else {
        continue;
      }
    }
    const int before = first_bad - 1;
    const int after = last_bad + 1;
    for (int f = first_bad; f <= last_bad; ++f) {
      if (before < 0) {
        p[f] = p[after];
      } else if (after >= n) {
        p[f] = p[before];
      } else {
        const double t = static_cast<double>(f - before) / (after - before);
        p[f] = (1 - t) * p[before] + t * p[after];
      }
    }
    bridged += last_bad - first_bad + 1;
    k = last;
  }
  return bridged;
}

std::vector<FrameRun> runs_below(const std::vector<double>& x, double threshold, int min_frames,
                                 int min_gap) {
  const int n = static_cast<int>(x.size());
  std::vector<FrameRun> runs;
  for (int t = 0; t < n;) {
    if (!(x[t] < threshold)) {
      ++t;
      continue;
    }
    int last = t;
    while (last + 1 < n && x[last + 1] < threshold) ++last;
    if (last - t + 1 >= min_frames) runs.push_back({t, last});
    t = last + 1;
  }
  std::vector<FrameRun> joined;
  for (const FrameRun& run : runs) {
    if (!joined.empty() && run.first - joined.back().last - 1 < min_gap) {
      joined.back().last = run.last;
    } else {
      joined.push_back(run);
    }
  }
  for (FrameRun& run : joined) {
    if (run.first < min_gap) run.first = 0;
    if (n - 1 - run.last < min_gap) run.last = n - 1;
  }
  return joined;
}

WristSignals wrist_signals(const HandTrack& track, const SegmentationOptions& options) {
  WristSignals signals;
  const int n = track.num_frames();
  if (n == 0) return signals;
  std::vector<Eigen::Vector3d> wrist = track.wrist;
  signals.glitch_frames = bridge_glitches(
      &wrist, track.frame_time, options.glitch_speed * track.arm_length,
      std::max(1, static_cast<int>(std::lround(options.glitch_seconds / track.frame_time))));
  HandTrack repaired_view;  // rest_position reads wrist and shoulder heights only
  repaired_view.wrist = std::move(wrist);
  repaired_view.shoulder = track.shoulder;
  signals.rest_position = rest_position(repaired_view, options.rest_height_fraction);
  std::vector<double> distance(n);
  for (int f = 0; f < n; ++f) {
    distance[f] = (repaired_view.wrist[f] - signals.rest_position).norm() / track.arm_length;
  }
  const std::vector<Eigen::Vector3d> velocity =
      differentiate(repaired_view.wrist, track.frame_time);
  std::vector<double> speed(n);
  for (int f = 0; f < n; ++f) speed[f] = velocity[f].norm() / track.arm_length;
  const double sigma = options.smoothing_seconds / track.frame_time;
  signals.distance = gaussian_smooth(distance, sigma);
  signals.speed = gaussian_smooth(speed, sigma);
  return signals;
}

namespace {

// Pushes the ends of the plateau around extremum c: the contiguous frames within `tolerance` of
// x[c]. A flat hold thus yields a cut where it starts and one where it ends.
void push_plateau(const std::vector<double>& x, int c, double tolerance, std::vector<int>* out) {
  int first = c;
  int last = c;
  const int n = static_cast<int>(x.size());
  while (first > 0 && std::abs(x[first - 1] - x[c]) <= tolerance) --first;
  while (last + 1 < n && std::abs(x[last + 1] - x[c]) <= tolerance) ++last;
  out->push_back(first);
  if (last != first) out->push_back(last);
}

}  // namespace

std::vector<int> find_extrema(const std::vector<double>& x, double prominence) {
  std::vector<int> extrema;
  const int n = static_cast<int>(x.size());
  if (n < 3 || !(prominence > 0)) return extrema;
  const double plateau = kPlateauFraction * prominence;
  // Zig-zag: follow the running extreme; confirm it once the signal has turned by `prominence`.
  int direction = 0;  // +1 rising (tracking a maximum), -1 falling (tracking a minimum)
  int candidate = 0;
  int low = 0;
  int high = 0;
  for (int t = 1; t < n; ++t) {
    if (direction == 0) {
      if (x[t] > x[high]) high = t;
      if (x[t] < x[low]) low = t;
      if (x[high] - x[low] >= prominence) {
        direction = high > low ? 1 : -1;
        candidate = high > low ? high : low;
        push_plateau(x, high > low ? low : high, plateau, &extrema);
      }
      continue;
    }
    const bool beyond = direction > 0 ? x[t] > x[candidate] : x[t] < x[candidate];
    if (beyond) {
      candidate = t;
    } else if (std::abs(x[candidate] - x[t]) >= prominence) {
      push_plateau(x, candidate, plateau, &extrema);
      direction = -direction;
      candidate = t;
    }
  }
  // The last running extreme already lies a full swing from the previous extremum: where it is a
  // plateau reaching the end (the wrist back at rest), its start is a cut too.
  if (direction != 0) push_plateau(x, candidate, plateau, &extrema);
  std::sort(extrema.begin(), extrema.end());
  extrema.erase(std::unique(extrema.begin(), extrema.end()), extrema.end());
  extrema.erase(
      std::remove_if(extrema.begin(), extrema.end(), [&](int i) { return i <= 0 || i >= n - 1; }),
      extrema.end());
  return extrema;
}

Phase classify_phase(double d_first, double d_last, double u_first, double u_last,
                     double mean_speed, double still_fraction, const SegmentationOptions& options) {
  if (options.still_fraction > 0 && still_fraction >= options.still_fraction) return Phase::kP3;
  const double dd = d_last - d_first;
  const double du = u_last - u_first;
  const bool d_static = std::abs(dd) < options.distance_tolerance;
  const bool u_static = std::abs(du) < options.speed_tolerance;
  if (d_static && u_static) return Phase::kP3;
  // d static but u changes: a hold if the wrist is slow, else the sign of d decides.
  if (d_static && mean_speed < options.static_speed) return Phase::kP3;
  // u static but d changes: the sign of u decides; an exact tie counts as "not decreasing".
  const bool d_up = dd > 0;
  const bool u_up = du >= 0;
  if (d_up) return u_up ? Phase::kP1 : Phase::kP2;
  return u_up ? Phase::kP4 : Phase::kP5;
}

namespace {

Status check_segmentation_input(const HandTrack& track, const SegmentationOptions& options) {
  MOTIONDB_TRY_STATUS(options.validate());
  MOTIONDB_TRY_STATUS(check_frame_time(track.frame_time, side_name(track.side)));
  if (track.num_frames() == 0) {
    return Error(ErrorCode::kInvalidInput, side_name(track.side), "cannot segment an empty take");
  }
  return {};
}

int min_frames(const HandTrack& track, const SegmentationOptions& options) {
  return std::max(2, static_cast<int>(std::lround(options.min_segment_seconds / track.frame_time)));
}

// The cuts that start a new segment: every rest's two ends (`fixed`, already at least `min_len`
// apart and from the take's ends), then the others in order, each kept only when it leaves no
// piece shorter than `min_len` frames and does not fall inside a rest. A cut c starts a new
// segment at frame c.
std::vector<int> filter_cuts(std::vector<int> cuts, const std::vector<FrameRun>& rests, int n,
                             int min_len) {
  std::vector<int> fixed;
  for (const FrameRun& rest : rests) {
    if (rest.first > 0) fixed.push_back(rest.first);
    if (rest.last < n - 1) fixed.push_back(rest.last + 1);
  }
  const auto in_rest = [&](int cut) {
    for (const FrameRun& rest : rests) {
      if (cut > rest.first && cut <= rest.last) return true;
    }
    return false;
  };
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  std::vector<int> kept;
  int last = 0;
  auto next_fixed = fixed.begin();
  for (int cut : cuts) {
    while (next_fixed != fixed.end() && *next_fixed <= cut) last = *next_fixed++;
    const int until = next_fixed != fixed.end() ? *next_fixed : n;
    if (cut - last >= min_len && until - cut >= min_len && !in_rest(cut)) {
      kept.push_back(cut);
      last = cut;
    }
  }
  kept.insert(kept.end(), fixed.begin(), fixed.end());
  std::sort(kept.begin(), kept.end());
  kept.erase(std::unique(kept.begin(), kept.end()), kept.end());
  return kept;
}

int rest_min_frames(double seconds, double frame_time, int min_len) {
  return std::max(min_len, static_cast<int>(std::lround(seconds / frame_time)));
}

Segment make_segment(Side side, int first, int last, const WristSignals& s) {
  Segment segment;
  segment.hand = side;
  segment.first_frame = first;
  segment.last_frame = last;
  segment.d_first = s.distance[first];
  segment.d_last = s.distance[last];
  segment.u_first = s.speed[first];
  segment.u_last = s.speed[last];
  return segment;
}

}  // namespace

Result<std::vector<Segment>> segment_hand(const HandTrack& track,
                                          const SegmentationOptions& options) {
  MOTIONDB_TRY_STATUS(check_segmentation_input(track, options));
  const int n = track.num_frames();
  const WristSignals signals = wrist_signals(track, options);
  const int min_len = min_frames(track, options);
  std::vector<FrameRun> rests;
  if (options.rest_seconds > 0) {
    rests = runs_below(signals.speed, options.static_speed,
                       rest_min_frames(options.rest_seconds, track.frame_time, min_len), min_len);
  }
  // What the audit calls resting, whatever the rule's own rest_seconds.
  const std::vector<FrameRun> audit_rests = runs_below(
      signals.speed, options.static_speed,
      std::max(1, static_cast<int>(std::lround(kAuditRestSeconds / track.frame_time))), 1);
  std::vector<int> cuts = find_extrema(signals.distance, options.distance_prominence);
  const std::vector<int> speed_cuts = find_extrema(signals.speed, options.speed_prominence);
  cuts.insert(cuts.end(), speed_cuts.begin(), speed_cuts.end());
  const std::vector<int> kept = filter_cuts(std::move(cuts), rests, n, min_len);

  std::vector<Segment> segments;
  int first = 0;
  for (size_t i = 0; i <= kept.size(); ++i) {
    const int last = i < kept.size() ? kept[i] - 1 : n - 1;
    Segment segment = make_segment(track.side, first, last, signals);
    double mean_speed = 0;
    int still = 0;
    for (int f = first; f <= last; ++f) {
      mean_speed += signals.speed[f];
      if (signals.speed[f] < options.static_speed) ++still;
    }
    mean_speed /= segment.num_frames();
    const bool is_rest = std::any_of(rests.begin(), rests.end(), [&](const FrameRun& r) {
      return r.first == first && r.last == last;
    });
    segment.phase =
        is_rest ? Phase::kP3
                : classify_phase(segment.d_first, segment.d_last, segment.u_first, segment.u_last,
                                 mean_speed, static_cast<double>(still) / segment.num_frames(),
                                 options);
    for (const FrameRun& r : audit_rests) {
      segment.rest_frames += std::max(0, std::min(last, r.last) - std::max(first, r.first) + 1);
    }
    segments.push_back(segment);
    first = last + 1;
  }
  return segments;
}

Result<std::vector<Segment>> segment_two_phase(const HandTrack& track,
                                               const SegmentationOptions& options) {
  MOTIONDB_TRY_STATUS(check_segmentation_input(track, options));
  const int n = track.num_frames();
  const WristSignals signals = wrist_signals(track, options);
  // Runs of equal state.
  struct Run {
    int first, last;
    bool moving;
  };
  std::vector<Run> runs;
  for (int f = 0; f < n; ++f) {
    const bool moving = signals.speed[f] >= options.hold_speed;
    if (runs.empty() || runs.back().moving != moving) {
      runs.push_back({f, f, moving});
    } else {
      runs.back().last = f;
    }
  }
  // Merge short runs into the previous run (or the next, for the first), then re-join equal states.
  const int min_len = min_frames(track, options);
  std::vector<Run> merged;
  for (const Run& run : runs) {
    if (!merged.empty() &&
        (run.last - run.first + 1 < min_len || merged.back().moving == run.moving)) {
      merged.back().last = run.last;
    } else if (!merged.empty() && merged.back().last - merged.back().first + 1 < min_len) {
      merged.back().last = run.last;
      merged.back().moving = run.moving;
    } else {
      merged.push_back(run);
    }
  }
  std::vector<Segment> segments;
  for (const Run& run : merged) {
    Segment segment = make_segment(track.side, run.first, run.last, signals);
    segment.phase = run.moving ? Phase::kMotion : Phase::kHold;
    if (!segments.empty() && segments.back().phase == segment.phase) {
      segments.back().last_frame = run.last;
      segments.back().d_last = segment.d_last;
      segments.back().u_last = segment.u_last;
    } else {
      segments.push_back(segment);
    }
  }
  return segments;
}

}  // namespace motiondb
